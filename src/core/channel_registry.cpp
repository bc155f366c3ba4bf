#include "autopilot/core/channel_registry.hpp"

namespace autopilot::core {

ChannelBase* ChannelRegistry::Find(std::string_view name) const {
  for (const auto& c : channels_) {
    if (c->name() == name) return c.get();
  }
  return nullptr;
}

void ChannelRegistry::CheckNew(const ChannelSpec& spec, bool has_encoder,
                               const char* lcm_type) const {
  if (spec.name.empty() || Find(spec.name) != nullptr) {
    std::fprintf(stderr, "fatal: channel '%s' is empty or registered twice\n", spec.name.c_str());
    std::abort();
  }
  if (lcm_type != nullptr) {
    const std::string want = std::string("autopilot.") + lcm_type;
    if (spec.type != want) {
      std::fprintf(stderr, "fatal: channel '%s' is registered as type '%s' but carries %s\n",
                   spec.name.c_str(), spec.type.c_str(), want.c_str());
      std::abort();
    }
  }
  if (spec.logged && !has_encoder) {
    std::fprintf(stderr, "fatal: logged channel '%s' has no encoder\n", spec.name.c_str());
    std::abort();
  }
}

}  // namespace autopilot::core
