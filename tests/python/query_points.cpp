// The C++ side of tests/python/test_query.py: reads a cache file and N points and normals
// (raw float32, N x 3 each), looks every point up alone with CacheQuery::lookup (the single
// nearest lookup, not the batched one the Python module runs through queryJob) and checks it
// against CacheQuery::lookupViaTree (the OpenVDB tree, not the query tables); writes the
// irradiance (raw float32, N x 3). Usage: vdb_bake_query_points CACHE.vdb POINTS NORMALS OUT.
#include <cstdio>
#include <fstream>
#include <iterator>
#include <vector>

#include "vdb_bake/cache/query.h"
#include "vdb_bake/vdbio/cache_io.h"

using namespace vdb_bake;

static std::vector<openvdb::Vec3f> readVectors(const char* path) {
    std::ifstream in(path, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), {});
    std::vector<openvdb::Vec3f> v(bytes.size() / sizeof(openvdb::Vec3f));
    std::copy(bytes.begin(), bytes.begin() + std::ptrdiff_t(v.size() * sizeof(openvdb::Vec3f)),
              reinterpret_cast<char*>(v.data()));
    return v;
}

int main(int argc, char** argv) {
    if (argc != 5) {
        std::fprintf(stderr, "usage: %s CACHE.vdb POINTS NORMALS OUT\n", argv[0]);
        return 2;
    }
    openvdb::initialize();
    const OctreeCache cache = loadCache(argv[1]);
    const std::vector<openvdb::Vec3f> p = readVectors(argv[2]), n = readVectors(argv[3]);
    if (p.size() != n.size() || p.empty()) {
        std::fprintf(stderr, "%zu points, %zu normals\n", p.size(), n.size());
        return 1;
    }
    CacheQuery q(cache);
    std::vector<openvdb::Vec3f> out(p.size());
    for (size_t i = 0; i < p.size(); ++i) {
        out[i] = q.lookup(p[i], n[i]);
        if (out[i] != q.lookupViaTree(p[i], n[i])) {
            std::fprintf(stderr, "point %zu: the table lookup and the tree lookup differ\n", i);
            return 1;
        }
    }
    std::ofstream(argv[4], std::ios::binary)
        .write(reinterpret_cast<const char*>(out.data()), std::streamsize(out.size() * sizeof(out[0])));
    std::printf("%zu points looked up\n", p.size());
    return 0;
}
