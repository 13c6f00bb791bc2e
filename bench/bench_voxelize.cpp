// Voxelization of the 200k-triangle procedural scene at resolutions 512 and 1024 (issue #21):
// vdb_bake's exact CGAL voxelizer + normal clustering next to
// openvdb::tools::meshToUnsignedDistanceField (1-voxel band) on the same mesh, voxel size and
// transform, in the same binary. The benchmark argument is the resolution; the environment
// variable VDB_BAKE_BENCH_RESOLUTION, when set, replaces both with one resolution.
#include <cstdlib>

#include <benchmark/benchmark.h>
#include "vdb_bake/util/openvdb.h"
#include <openvdb/tools/MeshToVolume.h>

#include "procedural.h"
#include "vdb_bake/voxelize/voxelize.h"

using namespace vdb_bake;

namespace {

const Scene& scene() {
    static const Scene s = bench::displacedSpheres(200000);
    return s;
}

void resolutions(benchmark::internal::Benchmark* b) {
    if (const char* e = std::getenv("VDB_BAKE_BENCH_RESOLUTION")) {
        b->Arg(std::atoi(e));
        return;
    }
    b->Arg(512)->Arg(1024);
}

void BM_VdbBakeVoxelize(benchmark::State& state) {
    VoxelizeOptions opt;
    opt.resolution = int(state.range(0));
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

// The transform vdb_bake uses (voxel (0,0,0) centred on the bbox minimum, voxel size from
// chooseGrid); the mesh in world space, as meshToUnsignedDistanceField takes it.
void BM_OpenVdbMeshToUnsignedDistanceField(benchmark::State& state) {
    initOpenVdb();
    VoxelizeOptions opt;
    opt.resolution = int(state.range(0));
    const GridSpec g = chooseGrid(scene().bounds(), opt);
    auto xf = openvdb::math::Transform::createLinearTransform(g.voxelSize);
    xf->postTranslate(openvdb::Vec3d(g.origin.x, g.origin.y, g.origin.z));
    std::vector<openvdb::Vec3s> points;
    for (const auto& p : scene().positions) points.emplace_back(float(p.x), float(p.y), float(p.z));
    std::vector<openvdb::Vec3I> tris;
    for (const auto& t : scene().triangles) tris.emplace_back(t[0], t[1], t[2]);
    const std::vector<openvdb::Vec4I> quads;
    size_t voxels = 0;
    for (auto _ : state) {
        auto grid = openvdb::tools::meshToUnsignedDistanceField<openvdb::FloatGrid>(
            *xf, points, tris, quads, /*bandWidth=*/1.0f);
        voxels = grid->activeVoxelCount();
        benchmark::DoNotOptimize(voxels);
    }
    state.counters["triangles"] = double(tris.size());
    state.counters["voxels"] = double(voxels);
}

}  // namespace

BENCHMARK(BM_VdbBakeVoxelize)->Apply(resolutions)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_OpenVdbMeshToUnsignedDistanceField)
    ->Apply(resolutions)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(2.0);
BENCHMARK_MAIN();
