// `autopilot config --doc [--markdown]`: every config key with its unit, range, default and doc,
// from the one declaration table the reader reads them with (docs/config.md is its Markdown).

#include <cstdio>
#include <memory>
#include <string>

#include "app_config.hpp"
#include "commands.hpp"

namespace autopilot::app {

namespace {

struct ConfigArgs {
  bool doc = false;
  bool markdown = false;
};

}  // namespace

void AddConfigCommand(const CommandContext& ctx) {
  auto args = std::make_shared<ConfigArgs>();
  CLI::App* config = ctx.app->add_subcommand("config", "Describe the config file's keys");
  config->add_flag("--doc", args->doc, "Print every key: unit, range, default and what it does")
      ->required();
  config->add_flag("--markdown", args->markdown,
                   "As a Markdown table (docs/config.md is this output)");
  OnRun(config, ctx, [args] {
    const std::string doc = FormatConfigDoc(args->markdown);
    std::fwrite(doc.data(), 1, doc.size(), stdout);
    return 0;
  });
}

}  // namespace autopilot::app
