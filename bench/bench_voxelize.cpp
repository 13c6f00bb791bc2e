// Voxelization of the 200k-triangle procedural scene at resolution 512: vdb_bake's exact CGAL
// voxelizer + normal clustering next to openvdb::tools::meshToVolume (unsigned distance field,
// 1-voxel band) on the same mesh and voxel size, in the same binary.
#include <benchmark/benchmark.h>
#include <openvdb/tools/MeshToVolume.h>

#include "procedural.h"
#include "vdb_bake/voxelize/voxelize.h"

using namespace vdb_bake;

namespace {

const Scene& scene() {
    static const Scene s = bench::displacedSpheres(200000);
    return s;
}

int resolution() {
    static int r = [] {
        const char* e = std::getenv("VDB_BAKE_BENCH_RESOLUTION");
        return e ? std::atoi(e) : 512;
    }();
    return r;
}

void BM_VdbBakeVoxelize(benchmark::State& state) {
    VoxelizeOptions opt;
    opt.resolution = resolution();
    size_t voxels = 0, clusters = 0;
    for (auto _ : state) {
        VoxelizeStats st;
        OctreeCache c = voxelize(scene(), opt, &st);
        voxels = st.voxels;
        clusters = st.clusters;
        benchmark::DoNotOptimize(c.clusterCount());
    }
    state.counters["triangles"] = double(scene().triangleCount());
    state.counters["voxels"] = double(voxels);
    state.counters["clusters"] = double(clusters);
}

void BM_OpenVdbMeshToVolume(benchmark::State& state) {
    initOpenVdb();
    VoxelizeOptions opt;
    opt.resolution = resolution();
    const GridSpec g = chooseGrid(scene().bounds(), opt);
    auto xf = openvdb::math::Transform::createLinearTransform(g.voxelSize);
    xf->postTranslate(openvdb::Vec3d(g.origin.x, g.origin.y, g.origin.z));
    std::vector<openvdb::Vec3s> points;
    for (const auto& p : scene().positions) {
        const openvdb::Vec3d ip = xf->worldToIndex(openvdb::Vec3d(p.x, p.y, p.z));
        points.emplace_back(float(ip.x()), float(ip.y()), float(ip.z()));
    }
    std::vector<openvdb::Vec3I> tris;
    for (const auto& t : scene().triangles) tris.emplace_back(t[0], t[1], t[2]);
    size_t voxels = 0;
    for (auto _ : state) {
        openvdb::tools::QuadAndTriangleDataAdapter<openvdb::Vec3s, openvdb::Vec3I> mesh(points, tris);
        auto grid = openvdb::tools::meshToVolume<openvdb::FloatGrid>(
            mesh, *xf, 1.0f, 1.0f, openvdb::tools::UNSIGNED_DISTANCE_FIELD);
        voxels = grid->activeVoxelCount();
        benchmark::DoNotOptimize(voxels);
    }
    state.counters["triangles"] = double(tris.size());
    state.counters["voxels"] = double(voxels);
}

}  // namespace

BENCHMARK(BM_VdbBakeVoxelize)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_OpenVdbMeshToVolume)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK_MAIN();
