// The configuration files (`pallet locate --config`, `pallet rack --config`, `pallet
// check-volume --config`): any text must give a configuration whose options hold together or an
// InputError, never another exception or a crash; what is read back from a configuration written
// out is the same configuration.
//
// The input: the file's text, read both as the localizer's and as the rack's configuration.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "pallet/core/error.h"
#include "pallet/locate/config.h"
#include "pallet/rack/config.h"

namespace {

template <typename Config, typename Parse>
void Try(const std::string& text, Parse parse) {
  Config config;
  try {
    config = parse(text, "fuzz.yaml");
  } catch (const pallet::InputError&) {
    return;
  }
  config.Check();  // must not throw: the parser checks what it returns
  const Config again = parse(ConfigYaml(config), "again.yaml");
  const auto a = ListOptions(config), b = ListOptions(again);
  if (a.size() != b.size()) std::abort();
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].value != b[i].value) std::abort();  // written out, read back: not the same
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  Try<pallet::LocateConfig>(text, [](const std::string& t, const std::string& s) {
    return pallet::ParseLocateConfig(t, s);
  });
  Try<pallet::RackConfig>(text, [](const std::string& t, const std::string& s) {
    return pallet::ParseRackConfig(t, s);
  });
  return 0;
}
