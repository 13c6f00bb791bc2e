// A program outside the vdb_bake tree using the installed library: loads a cache, looks up
// the irradiance at the centre of a voxel and compares it with that voxel's stored cluster,
// and checks a missing file is reported through vdb_bake's typed error.
#include <cstdio>

#include <vdb_bake/cache/cache_io.h>
#include <vdb_bake/cache/query.h>
#include <vdb_bake/util/error.h>
#include <vdb_bake/version.h>

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: downstream CACHE.vdb\n");
        return 2;
    }
    try {
        vdb_bake::loadCache(std::string(argv[1]) + ".missing");
        std::fprintf(stderr, "downstream: loading a missing file did not throw\n");
        return 1;
    } catch (const vdb_bake::InputError& e) {
        std::printf("downstream: expected error: %s\n", e.what());
    }
    const vdb_bake::OctreeCache cache = vdb_bake::loadCache(argv[1]);
    vdb_bake::CacheQuery query(cache);
    // The lit voxel with one cluster that comes first in tree order.
    for (auto it = cache.indexGrid().tree().cbeginValueOn(); it; ++it) {
        const vdb_bake::Cluster& c = cache.clusters()[size_t(it.getValue())];
        if (c.next != -1 || !(c.irradiance[0][1] > 0.f)) continue;
        const openvdb::Vec3d centre = cache.transform().indexToWorld(it.getCoord());
        const openvdb::Vec3f e = query.lookup(openvdb::Vec3f(centre), c.normal);
        const openvdb::Coord ijk = it.getCoord();
        std::printf("downstream: vdb_bake %s, %zu voxels, voxel (%d, %d, %d): lookup (%g, %g, %g), "
                    "stored (%g, %g, %g)\n", vdb_bake::kVersion, cache.voxelCount(), ijk.x(), ijk.y(),
                    ijk.z(), e[0], e[1], e[2], c.irradiance[0][0], c.irradiance[0][1], c.irradiance[0][2]);
        if (e != c.irradiance[0]) {
            std::fprintf(stderr, "downstream: lookup differs from the stored cluster\n");
            return 1;
        }
        std::printf("downstream: ok\n");
        return 0;
    }
    std::fprintf(stderr, "downstream: no lit single-cluster voxel in %s\n", argv[1]);
    return 1;
}
