// Kit files (docs/KITS.md) with the shapes and meshes they name: kits::LoadKit on KIT/kit.json of
// an unpacked folder (fuzz_files.h), then what `kits show` prints of it. Every rejection must be
// an InputError (a one-line message naming the file and field); anything else escapes and is a
// finding.
#include <cstdint>

#include "form2fit/common/error.h"
#include "form2fit/kits/kit_model.h"
#include "fuzz_files.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static form2fit::fuzz::ScratchDir scratch("kit");
  const auto& dir = scratch.Fresh();
  form2fit::fuzz::UnpackFiles(data, size, dir);
  try {
    const form2fit::kits::KitModel kit = form2fit::kits::LoadKit(dir / "kit.json");
    (void)form2fit::kits::KitSummary(kit).dump();
    for (size_t s = 0; s < kit.slots.size(); ++s) (void)kit.CavityTopOutline(int(s));
  } catch (const form2fit::InputError&) {
  }
  return 0;
}
