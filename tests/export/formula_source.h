// A stand-in for a bake in the export tests (mesh_light_test.cpp, lightmap_test.cpp): an
// IrradianceSource answering E(p) from a formula, so every looked-up value is known exactly.
#pragma once

#include <functional>
#include <memory>

#include <glm/vec3.hpp>

#include "vdb_bake/cache/irradiance_source.h"

namespace vdb_bake::test {

using Field = std::function<glm::vec3(const glm::vec3&)>;

// Irradiance E(p) on the side whose normal has z > 0 (the front of the test meshes, which lie in
// z = 0 wound counter-clockwise seen from +z), @p back on the other side.
class FormulaSource : public IrradianceSource {
public:
    FormulaSource(Field front, Field back) : mFront(std::move(front)), mBack(std::move(back)) {}
    std::unique_ptr<IrradianceLookup> makeLookup() const override {
        return std::make_unique<Lookup>(*this);
    }
    const char* name() const override { return "formula"; }

private:
    struct Lookup : IrradianceLookup {
        explicit Lookup(const FormulaSource& s) : src(s) {}
        void lookupBatch(const openvdb::Vec3f* p, const openvdb::Vec3f* n, openvdb::Vec3f* out,
                         size_t count) override {
            for (size_t i = 0; i < count; ++i) {
                const glm::vec3 q(p[i][0], p[i][1], p[i][2]);
                const glm::vec3 e = n[i][2] > 0.f ? src.mFront(q) : src.mBack(q);
                out[i] = openvdb::Vec3f(e.x, e.y, e.z);
            }
        }
        const FormulaSource& src;
    };
    Field mFront, mBack;
};

inline const Field kBlack = [](const glm::vec3&) { return glm::vec3(0.f); };

}  // namespace vdb_bake::test
