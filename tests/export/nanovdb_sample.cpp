// Writes the .nvdb that the NanoVDB tools read in the test `clients.nanovdb_tools`
// (tests/export/nanovdb_tools.sh): the bundled Cornell box at resolution 24, 2e4 photons, with
// its display grids. Usage: vdb_bake_nanovdb_sample SCENE.json OUT.nvdb [RESOLUTION [PHOTONS]]
// (also a quick way to time the export of a bigger cache: it prints the export's seconds).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <vector>

#include "vdb_bake/util/openvdb.h"

#include "vdb_bake/export/nanovdb_export.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/voxelize/voxelize.h"

int main(int argc, char** argv) {
    if (argc < 3 || argc > 5) {
        std::fprintf(stderr, "usage: %s SCENE.json OUT.nvdb [RESOLUTION [PHOTONS]]\n", argv[0]);
        return 2;
    }
    try {
        vdb_bake::initOpenVdb();
        const vdb_bake::Scene scene = vdb_bake::loadScene(argv[1]);
        vdb_bake::VoxelizeOptions vo;
        vo.resolution = argc > 3 ? std::atoi(argv[3]) : 24;
        std::vector<openvdb::Vec3f> albedo;
        vdb_bake::OctreeCache cache = vdb_bake::voxelize(scene, vo, nullptr, &albedo);
        vdb_bake::PhotonOptions po;
        po.photons = argc > 4 ? std::strtoull(argv[4], nullptr, 10) : 20000;
        vdb_bake::bakePhotons(scene, cache, po);
        vdb_bake::NanoVdbExportOptions o;
        o.clusterAlbedo = &albedo;
        const auto t0 = std::chrono::steady_clock::now();
        const vdb_bake::NanoVdbExportStats st = vdb_bake::writeNanoVdb(cache, argv[2], o);
        const double s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::printf("%s: %llu voxels, %u grids, %u layers, %u split groups, %llu bytes, %.3f s\n",
                    argv[2], static_cast<unsigned long long>(st.voxels), st.grids, st.layers,
                    st.splitGroups, static_cast<unsigned long long>(st.bytes), s);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "vdb_bake_nanovdb_sample: error: %s\n", e.what());
        return 1;
    }
    return 0;
}
