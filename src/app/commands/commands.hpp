// Every tool subcommand's registration function; main.cpp calls them in this order (the order
// of `autopilot --help`). One line per command file in this folder.
#pragma once

#include "command.hpp"

namespace autopilot::app {

void AddDecodeCommands(const CommandContext& ctx);
void AddEvalEstimationCommands(const CommandContext& ctx);
void AddEstopCommand(const CommandContext& ctx);
void AddOperatorCommand(const CommandContext& ctx);
void AddEvalTrajectoryCommand(const CommandContext& ctx);
void AddRouteCommands(const CommandContext& ctx);
void AddSegmentCommands(const CommandContext& ctx);
void AddCalibrateCommands(const CommandContext& ctx);
void AddOmniCommand(const CommandContext& ctx);
void AddConfigCommand(const CommandContext& ctx);
void AddCompareCommand(const CommandContext& ctx);
void AddSiteCommands(const CommandContext& ctx);
void AddExportCommands(const CommandContext& ctx);
void AddDoctorCommand(const CommandContext& ctx);

inline constexpr void (*kAddCommands[])(const CommandContext&) = {
    AddDecodeCommands,        AddEvalEstimationCommands, AddEstopCommand,    AddOperatorCommand,
    AddEvalTrajectoryCommand, AddRouteCommands,          AddSegmentCommands, AddCalibrateCommands,
    AddOmniCommand,           AddConfigCommand,          AddCompareCommand,  AddSiteCommands,
    AddExportCommands,        AddDoctorCommand,
};

}  // namespace autopilot::app
