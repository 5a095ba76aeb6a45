// Mesh files as `kits make` reads them: the first byte picks the extension (.obj, .stl, .OBJ,
// .STL), the rest is the file. geometry::ReadMesh, then kits::ObjectFromMesh (footprint,
// symmetry, convex collision pieces) for meshes small enough to stay under a second per input.
#include <cstdint>
#include <fstream>

#include "form2fit/common/error.h"
#include "form2fit/geometry/mesh.h"
#include "form2fit/kits/kit_model.h"
#include "fuzz_files.h"

namespace {
// ObjectFromMesh's cost grows with the triangles (one Clipper union per triangle); real parts in
// the library have up to a few hundred.
constexpr size_t kMaxTrianglesForObject = 400;
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static form2fit::fuzz::ScratchDir scratch("mesh");
  if (size == 0) return 0;
  static const char* kExtensions[] = {".obj", ".stl", ".OBJ", ".STL"};
  const auto path = scratch.Fresh() / (std::string("mesh") + kExtensions[data[0] % 4]);
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(data + 1), std::streamsize(size - 1));
  try {
    const form2fit::geometry::TriangleMesh mesh = form2fit::geometry::ReadMesh(path);
    if (mesh.triangles.size() <= kMaxTrianglesForObject)
      (void)form2fit::kits::ObjectFromMesh("fuzz", path, form2fit::kits::MeshImport{}, 0.8, -1);
  } catch (const form2fit::InputError&) {
  }
  return 0;
}
