// `autopilot config --doc [--markdown]`: every config key with its unit, range, default and doc,
// from the one declaration table the reader reads them with (docs/config.md is its Markdown).
// `autopilot config --values F`: every key as the file F (with what it overlays) sets it.

#include <cstdio>
#include <memory>
#include <string>

#include "autopilot/config/app_config.hpp"
#include "commands.hpp"
#include "task_table.hpp"

namespace autopilot::app {

using namespace autopilot::config;

namespace {

struct ConfigArgs {
  bool doc = false;
  bool markdown = false;
  std::string values;
};

}  // namespace

void AddConfigCommand(const CommandContext& ctx) {
  auto args = std::make_shared<ConfigArgs>();
  CLI::App* config = ctx.app->add_subcommand("config", "Describe the config file's keys");
  auto* doc_flag = config->add_flag("--doc", args->doc,
                                    "Print every key: unit, range, default and what it does");
  config->add_flag("--markdown", args->markdown,
                   "As a Markdown table (docs/config.md is this output)");
  auto* values = config->add_option(
      "--values", args->values,
      "Print every key as this config file (and the file it overlays) sets it, defaults included");
  doc_flag->excludes(values);
  OnRun(config, ctx, [args] {
    if (!args->doc && args->values.empty()) {
      std::fprintf(stderr, "autopilot config: give --doc or --values F\n");
      return 2;
    }
    if (!args->values.empty()) {
      auto c = LoadAppConfig(args->values, app::TaskSpecs());
      if (!c.ok()) {
        std::fprintf(stderr, "%s\n", c.status().ToString().c_str());
        return 2;
      }
      const std::string text = FormatConfigValues(*c);
      std::fwrite(text.data(), 1, text.size(), stdout);
      return 0;
    }
    const std::string doc = FormatConfigDoc(args->markdown);
    std::fwrite(doc.data(), 1, doc.size(), stdout);
    return 0;
  });
}

}  // namespace autopilot::app
