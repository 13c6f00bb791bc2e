// Fuzzes the JSON scene parser (loadScene on a .json file). The scratch directory holds a valid
// tri.obj/tri.mtl so that inputs referencing them reach the transform and material code.
#include "fuzz_input.h"
#include "vdb_bake/scene/import.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    const auto& d = vdb_bake::fuzz::scratchDir();
    std::ofstream(d / "tri.mtl") << "newmtl lamp\nKd 0.5 0.5 0.5\nKe 1 1 1\nnewmtl wall\nKd 0.8 0.8 0.8\n";
    std::ofstream(d / "tri.obj") << "mtllib tri.mtl\nusemtl lamp\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
                                    "usemtl wall\nv 0 0 1\nv 1 0 1\nv 0 1 1\nf 4 5 6\n";
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string path = vdb_bake::fuzz::writeInput("scene.json", data, size);
    return vdb_bake::fuzz::expectOnlyErrors([&] { vdb_bake::loadScene(path); });
}
