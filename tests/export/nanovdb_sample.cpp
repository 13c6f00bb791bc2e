// Writes the .nvdb that the NanoVDB tools read in the test `clients.nanovdb_tools`
// (tests/export/nanovdb_tools.sh): the bundled Cornell box at resolution 24, 2e4 photons, with
// its display grids. Usage: vdb_bake_nanovdb_sample SCENE.json OUT.nvdb
#include <cstdio>
#include <exception>
#include <vector>

#include "vdb_bake/util/openvdb.h"

#include "vdb_bake/export/nanovdb_export.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/voxelize/voxelize.h"

int main(int argc, char** argv) {
    if (argc != 3) {
        std::fprintf(stderr, "usage: %s SCENE.json OUT.nvdb\n", argv[0]);
        return 2;
    }
    try {
        vdb_bake::initOpenVdb();
        const vdb_bake::Scene scene = vdb_bake::loadScene(argv[1]);
        vdb_bake::VoxelizeOptions vo;
        vo.resolution = 24;
        std::vector<openvdb::Vec3f> albedo;
        vdb_bake::OctreeCache cache = vdb_bake::voxelize(scene, vo, nullptr, &albedo);
        vdb_bake::PhotonOptions po;
        po.photons = 20000;
        vdb_bake::bakePhotons(scene, cache, po);
        vdb_bake::NanoVdbExportOptions o;
        o.clusterAlbedo = &albedo;
        const vdb_bake::NanoVdbExportStats st = vdb_bake::writeNanoVdb(cache, argv[2], o);
        std::printf("%s: %u grids, %u layers, %u split groups, %llu bytes\n", argv[2], st.grids,
                    st.layers, st.splitGroups, static_cast<unsigned long long>(st.bytes));
    } catch (const std::exception& e) {
        std::fprintf(stderr, "vdb_bake_nanovdb_sample: error: %s\n", e.what());
        return 1;
    }
    return 0;
}
