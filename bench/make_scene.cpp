// vdb_bake_make_scene: writes bench/procedural.h's displaced-spheres scene as OBJ + MTL, so the
// CLI can bake the production-scale scenes of issue #21 (e.g. 1M triangles at resolution 1024;
// bench/scale_bake runs that). Not a benchmark itself: the scene is the same mesh
// bench_voxelize and bench/compare build in memory, for a given triangle count.
#include <cstdio>
#include <filesystem>
#include <string>

#include <CLI/CLI.hpp>

#include "procedural.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/error.h"

using namespace vdb_bake;

namespace {

// Writes @p text's producer into @p out's temporary file; throws InputError naming the file on a
// write error (a full disk among them).
template <typename Fn>
void writeTo(AtomicOutput& out, Fn&& produce) {
    FILE* f = std::fopen(out.tempPath().c_str(), "w");
    if (!f) throw InputError(out.finalPath() + ": cannot write");
    produce(f);
    const bool bad = std::ferror(f) != 0;
    if (std::fclose(f) != 0 || bad) throw InputError(out.finalPath() + ": cannot write");
    out.finish();
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app("vdb_bake_make_scene: the procedural displaced-spheres scene as OBJ + MTL");
    double triangles = 1e6;
    std::string output;
    app.add_option("--triangles", triangles, "About this many triangles (18 spheres in a box)")
        ->capture_default_str()
        ->check(CLI::Range(1e3, 1e8));
    app.add_option("-o,--output", output, "Output .obj (the .mtl is written next to it)")->required();
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    }
    try {
        // CLI11's Range lets NaN through (every comparison with it is false).
        if (!(triangles >= 1e3 && triangles <= 1e8))
            throw InputError("--triangles: " + std::to_string(triangles) + " is not in [1e3, 1e8]");
        const std::filesystem::path objPath(output);
        if (objPath.extension() != ".obj") throw InputError("-o: " + output + " must end in .obj");
        std::filesystem::path mtlPath = objPath;
        mtlPath.replace_extension(".mtl");
        const Scene s = bench::displacedSpheres(size_t(triangles));

        AtomicOutput mtl(mtlPath.string()), obj(objPath.string());
        writeTo(mtl, [&](FILE* f) {
            for (const auto& m : s.materials)
                std::fprintf(f, "newmtl %s\nKd %.9g %.9g %.9g\nKe %.9g %.9g %.9g\n\n", m.name.c_str(),
                             m.albedo.x, m.albedo.y, m.albedo.z, m.emission.x, m.emission.y,
                             m.emission.z);
        });
        writeTo(obj, [&](FILE* f) {
            std::fprintf(f, "# bench/procedural.h displacedSpheres(%zu)\nmtllib %s\n", size_t(triangles),
                         mtlPath.filename().string().c_str());
            for (const auto& p : s.positions) std::fprintf(f, "v %.9g %.9g %.9g\n", p.x, p.y, p.z);
            uint32_t current = ~0u;
            for (size_t i = 0; i < s.triangles.size(); ++i) {
                if (s.triangleMaterial[i] != current) {
                    current = s.triangleMaterial[i];
                    std::fprintf(f, "usemtl %s\n", s.materials[current].name.c_str());
                }
                std::fprintf(f, "f %u %u %u\n", s.triangles[i][0] + 1, s.triangles[i][1] + 1,
                             s.triangles[i][2] + 1);
            }
        });
        mtl.commit();
        obj.commit();
        std::printf("wrote %s (%zu triangles, %zu vertices) and %s\n", output.c_str(),
                    s.triangles.size(), s.positions.size(), mtlPath.string().c_str());
    } catch (const std::exception& e) {
        std::fprintf(stderr, "vdb_bake_make_scene: error: %s\n", e.what());
        return 1;
    }
    return 0;
}
