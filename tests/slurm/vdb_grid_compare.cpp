// vdb_grid_compare: test helper that says whether two .vdb files hold the same grids, bit for bit.
// Used by the Slurm farm test (tests/slurm/farm_bake_test.sh) to compare a cache merged from
// shards with a single-process bake of the same photons: the files differ in their file-level
// metadata (command line, shard list), so `cmp` cannot be used, and Debian's pyopenvdb cannot load
// the int32 grids.
//
// Same grids means: the same grid names; for each, the same value type, transform, background,
// grid metadata (but for the file's metadata, which vdb_bake copies onto every grid), active
// voxel count, and the same active voxels (index-space coordinates) with
// byte-identical values, in tree order. File metadata is not compared except the keys given with
// --same-meta, which must be present in both with the same value.
//
// Usage: vdb_grid_compare A.vdb B.vdb [--same-meta KEY]...
// Exit 0: same; 1: different (each difference on stderr, then a summary line); 2: usage/IO error.
#include <openvdb/openvdb.h>

#include <cstring>
#include <iostream>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace {

struct Grids {
    openvdb::MetaMap::Ptr fileMeta;
    std::map<std::string, openvdb::GridBase::Ptr> byName;
};

Grids readAll(const std::string& path) {
    openvdb::io::File file(path);
    file.open(false);
    Grids g;
    g.fileMeta = file.getMetadata();
    openvdb::GridPtrVecPtr grids = file.getGrids();
    for (const auto& grid : *grids) {
        if (!g.byName.emplace(grid->getName(), grid).second) {
            throw std::runtime_error(path + ": two grids named '" + grid->getName() + "'");
        }
    }
    file.close();
    return g;
}

// The grid metadata items of @p a and @p b that differ, leaving out @p skip: vdb_bake copies the
// file's metadata onto every grid, and those items (command line, shard list) are file-level.
std::string metaDiff(const openvdb::MetaMap& a, const openvdb::MetaMap& b,
                     const std::set<std::string>& skip) {
    std::map<std::string, std::pair<std::string, std::string>> items;
    for (auto it = a.beginMeta(); it != a.endMeta(); ++it) items[it->first].first = "=" + it->second->str();
    for (auto it = b.beginMeta(); it != b.endMeta(); ++it) items[it->first].second = "=" + it->second->str();
    std::string diff;
    for (const auto& [key, values] : items) {
        if (skip.count(key) || values.first == values.second) continue;
        diff += " " + key + (values.first.empty() ? " (none)" : values.first) + " vs " +
                (values.second.empty() ? "(none)" : values.second.substr(1)) + ";";
    }
    return diff;
}

// Compares the active voxels of two grids of one type; returns the first difference or "".
template <typename GridT>
std::string compareTyped(const GridT& a, const GridT& b) {
    using ValueT = typename GridT::ValueType;
    const ValueT bgA = a.background(), bgB = b.background();
    if (std::memcmp(&bgA, &bgB, sizeof(ValueT)) != 0) return "backgrounds differ";
    if (a.activeVoxelCount() != b.activeVoxelCount()) {
        return "active voxels " + std::to_string(a.activeVoxelCount()) + " vs " +
               std::to_string(b.activeVoxelCount());
    }
    auto ia = a.cbeginValueOn();
    auto ib = b.cbeginValueOn();
    for (; ia && ib; ++ia, ++ib) {
        if (ia.getCoord() != ib.getCoord() || ia.isVoxelValue() != ib.isVoxelValue()) {
            return "active voxels differ at index " + ia.getCoord().asVec3i().str() + " vs " +
                   ib.getCoord().asVec3i().str();
        }
        const ValueT va = *ia, vb = *ib;
        if (std::memcmp(&va, &vb, sizeof(ValueT)) != 0) {
            return "values differ at index " + ia.getCoord().asVec3i().str();
        }
    }
    if (ia || ib) return "one grid has more active values";
    return "";
}

std::string compareGrids(const openvdb::GridBase& a, const openvdb::GridBase& b,
                         const std::set<std::string>& fileKeys) {
    if (a.type() != b.type()) return "types " + a.type() + " vs " + b.type();
    if (a.transform() != b.transform()) return "transforms differ";
    const std::string meta = metaDiff(a, b, fileKeys);
    if (!meta.empty()) return "grid metadata differ:" + meta;
    std::string diff = "unsupported grid type " + a.type();
    a.apply<openvdb::GridTypes>([&](const auto& ga) {
        using GridT = std::decay_t<decltype(ga)>;
        diff = compareTyped(ga, static_cast<const GridT&>(b));
    });
    return diff;
}

}  // namespace

int main(int argc, char** argv) {
    std::vector<std::string> args(argv + 1, argv + argc);
    std::vector<std::string> paths, sameMeta;
    for (size_t i = 0; i < args.size(); ++i) {
        if (args[i] == "--same-meta" && i + 1 < args.size()) {
            sameMeta.push_back(args[++i]);
        } else if (args[i].rfind("--", 0) == 0) {
            std::cerr << "vdb_grid_compare: unknown option '" << args[i] << "'\n";
            return 2;
        } else {
            paths.push_back(args[i]);
        }
    }
    if (paths.size() != 2) {
        std::cerr << "usage: vdb_grid_compare A.vdb B.vdb [--same-meta KEY]...\n";
        return 2;
    }
    openvdb::initialize();
    Grids a, b;
    try {
        a = readAll(paths[0]);
        b = readAll(paths[1]);
    } catch (const std::exception& e) {
        std::cerr << "vdb_grid_compare: " << e.what() << "\n";
        return 2;
    }
    std::set<std::string> fileKeys;
    for (const auto* m : {a.fileMeta.get(), b.fileMeta.get()}) {
        for (auto it = m->beginMeta(); it != m->endMeta(); ++it) fileKeys.insert(it->first);
    }
    int differences = 0;
    for (const auto& [name, grid] : a.byName) {
        auto other = b.byName.find(name);
        if (other == b.byName.end()) {
            std::cerr << "grid " << name << ": only in " << paths[0] << "\n";
            ++differences;
            continue;
        }
        const std::string diff = compareGrids(*grid, *other->second, fileKeys);
        if (!diff.empty()) {
            std::cerr << "grid " << name << ": " << diff << "\n";
            ++differences;
        }
    }
    for (const auto& [name, grid] : b.byName) {
        if (!a.byName.count(name)) {
            std::cerr << "grid " << name << ": only in " << paths[1] << "\n";
            ++differences;
        }
    }
    for (const std::string& key : sameMeta) {
        const auto ma = (*a.fileMeta)[key], mb = (*b.fileMeta)[key];
        if (!ma || !mb || ma->str() != mb->str()) {
            std::cerr << "file metadata " << key << ": '" << (ma ? ma->str() : "(none)")
                      << "' vs '" << (mb ? mb->str() : "(none)") << "'\n";
            ++differences;
        }
    }
    if (differences > 0) {
        std::cerr << "vdb_grid_compare: " << differences << " difference(s) between " << paths[0]
                  << " and " << paths[1] << "\n";
        return 1;
    }
    std::cout << "vdb_grid_compare: " << a.byName.size() << " grids identical";
    if (!sameMeta.empty()) std::cout << ", " << sameMeta.size() << " metadata keys equal";
    std::cout << "\n";
    return 0;
}
