// `autopilot decode nmea|ydlidar|link FILE`: a raw byte capture through the real driver.

#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>

#include "autopilot/drivers/link_decode.hpp"
#include "autopilot/drivers/nmea_decode.hpp"
#include "autopilot/drivers/ydlidar_decode.hpp"
#include "commands.hpp"

namespace autopilot::app {
namespace {

using DecodeFn = int (*)(std::istream&, std::ostream&);

int RunDecode(const std::string& capture, DecodeFn decode) {
  if (capture == "-") return decode(std::cin, std::cout);
  std::ifstream file(capture, std::ios::binary);
  if (!file) {
    std::fprintf(stderr, "autopilot: cannot open capture %s\n", capture.c_str());
    return 2;
  }
  return decode(file, std::cout);
}

}  // namespace

void AddDecodeCommands(const CommandContext& ctx) {
  CLI::App* decode = ctx.app->add_subcommand(
      "decode",
      "Run a raw byte capture through a real driver and print what it decodes (field debugging)");
  decode->require_subcommand(1);
  struct Kind {
    const char* name;
    const char* help;
    DecodeFn fn;
  };
  const Kind kinds[] = {
      {"nmea", "NMEA 0183 from the GNSS: one JSON line per fix epoch, then counters",
       [](std::istream& in, std::ostream& out) { return drivers::DecodeNmea(in, out); }},
      {"ydlidar", "YDLIDAR X4 bytes: one JSON line per scan, then counters",
       drivers::DecodeYdlidar},
      {"link", "Mega link frames (either direction): one JSON line per frame, then counters",
       drivers::DecodeLink}};
  auto capture = std::make_shared<std::string>();
  for (const Kind& k : kinds) {
    CLI::App* d = decode->add_subcommand(k.name, k.help);
    d->add_option("FILE", *capture, "Raw capture (\"-\" = standard input)")->required();
    OnRun(d, ctx, [capture, fn = k.fn] { return RunDecode(*capture, fn); });
  }
}

}  // namespace autopilot::app
