// Fuzzes mesh import through Assimp and vdb_bake's checks (importMesh). The first byte picks the
// format (.obj, .ply, .gltf, .glb), the rest is the file.
#include "fuzz_input.h"
#include "vdb_bake/scene/import.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    if (size < 1) return 0;
    static const char* kExt[] = {".obj", ".ply", ".gltf", ".glb"};
    const std::string path = vdb_bake::fuzz::writeInput(std::string("mesh") + kExt[data[0] % 4], data + 1, size - 1);
    return vdb_bake::fuzz::expectOnlyErrors([&] { vdb_bake::loadScene(path); });
}
