// JSON scene files (format: docs/SCENE_FORMAT.md). Unknown keys are errors, as a misspelt key
// silently ignored would bake the wrong scene.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>

#include <glm/gtc/matrix_transform.hpp>
#include <nlohmann/json.hpp>

#include "vdb_bake/scene/camera_rules.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/scene/material_ranges.h"
#include "vdb_bake/scene/texture.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/util/random.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace vdb_bake {

namespace {

struct Ctx {
    std::string file;
    [[noreturn]] void fail(const std::string& where, const std::string& what) const {
        throw InputError(file + ": " + where + ": " + what);
    }
    void allowOnly(const json& obj, const std::string& where,
                   std::initializer_list<const char*> keys) const {
        if (!obj.is_object()) fail(where, "expected an object");
        std::set<std::string> ok(keys.begin(), keys.end());
        for (auto it = obj.begin(); it != obj.end(); ++it)
            if (!ok.count(it.key())) fail(where, "unknown key '" + it.key() + "'");
    }
    double number(const json& j, const std::string& where) const {
        if (!j.is_number()) fail(where, "expected a number");
        double v = j.get<double>();
        if (!std::isfinite(v)) fail(where, "is not finite");
        return v;
    }
    glm::dvec3 vec3(const json& j, const std::string& where) const {
        if (!j.is_array() || j.size() != 3) fail(where, "expected an array of 3 numbers");
        return {number(j[0], where), number(j[1], where), number(j[2], where)};
    }
    /// A colour given as one number (grey) or three.
    glm::dvec3 colour(const json& j, const std::string& where) const {
        if (j.is_number()) {
            double v = number(j, where);
            return glm::dvec3(v);
        }
        return vec3(j, where);
    }
};

// A point or spot light's Blender radius (world units, >= 0) and soft falloff (a boolean,
// Blender's default true), when given.
template <typename LightT>
void lightRadius(const Ctx& c, const json& j, const std::string& where, LightT& l) {
    if (j.contains("radius")) {
        const double r = c.number(j["radius"], where + ".radius");
        if (!(r >= 0.0 && r <= kMaxWorldCoordinate))
            c.fail(where + ".radius",
                   std::string("must be in [0, ") + kMaxWorldCoordinateText + "] world units");
        l.radius = float(r);
    }
    if (j.contains("soft_falloff")) {
        if (!j["soft_falloff"].is_boolean())
            c.fail(where + ".soft_falloff", "expected true or false");
        l.softFalloff = j["soft_falloff"].get<bool>();
    }
}

glm::dmat4 parseTransform(const Ctx& c, const json& j, const std::string& where) {
    if (j.contains("matrix")) {
        c.allowOnly(j, where, {"matrix"});
        const json& m = j["matrix"];
        if (!m.is_array() || m.size() != 16)
            c.fail(where + ".matrix", "expected 16 numbers (row-major)");
        glm::dmat4 M(1.0);
        for (int r = 0; r < 4; ++r)
            for (int col = 0; col < 4; ++col)
                M[col][r] = c.number(m[r * 4 + col], where + ".matrix");
        // An affine transform: a bottom row of [0, 0, 0, 1] (the translation read as a bottom row
        // is a column-major matrix, whose translation was dropped silently).
        if (!(M[0][3] == 0.0 && M[1][3] == 0.0 && M[2][3] == 0.0 && M[3][3] == 1.0))
            c.fail(where + ".matrix",
                   "the last row (numbers 13-16) must be 0, 0, 0, 1: an affine matrix, "
                   "row-major (a column-major matrix has its translation there)");
        return M;
    }
    c.allowOnly(j, where, {"translate", "rotate_deg", "scale"});
    glm::dmat4 M(1.0);
    // world = T * Rz * Ry * Rx * S * local
    if (j.contains("translate"))
        M = glm::translate(M, c.vec3(j["translate"], where + ".translate"));
    if (j.contains("rotate_deg")) {
        glm::dvec3 r = glm::radians(c.vec3(j["rotate_deg"], where + ".rotate_deg"));
        M = glm::rotate(M, r.z, glm::dvec3(0, 0, 1));
        M = glm::rotate(M, r.y, glm::dvec3(0, 1, 0));
        M = glm::rotate(M, r.x, glm::dvec3(1, 0, 0));
    }
    if (j.contains("scale")) {
        glm::dvec3 s = j["scale"].is_number() ? glm::dvec3(c.number(j["scale"], where + ".scale"))
                                              : c.vec3(j["scale"], where + ".scale");
        if (s.x == 0 || s.y == 0 || s.z == 0) c.fail(where + ".scale", "must be non-zero");
        M = glm::scale(M, s);
    }
    return M;
}

void applyOverride(const Ctx& c, const json& j, const std::string& where, Material& m) {
    c.allowOnly(j, where,
                {"albedo", "emission", "albedo_texture", "metallic_roughness_texture",
                 "emission_texture", "metallic", "roughness", "specular", "ior", "transmission"});
    // The BSDF's parameters, each in its range (kMaterialParameters, scene/scene.h).
    for (const MaterialParameter& p : kMaterialParameters) {
        if (!j.contains(p.key)) continue;
        const double x = c.number(j[p.key], where + "." + p.key);
        if (!p.range.admits(x)) c.fail(where + "." + p.key, std::string("must be ") + p.range.text);
        m.*p.field = float(x);
    }
    // An image file relative to the scene file, or null to drop the mesh's own texture.
    const auto texture = [&](const char* key, TextureRef& ref) {
        if (!j.contains(key)) return;
        const json& t = j[key];
        const std::string at = where + "." + key;
        if (t.is_null()) {
            ref = TextureRef{};
            return;
        }
        if (!t.is_string()) c.fail(at, "expected a string (an image file) or null");
        const std::string name = t.get<std::string>();
        if (name.empty()) c.fail(at, "is empty");
        if (name.find('\0') != std::string::npos) c.fail(at, "contains a NUL character");
        fs::path file = name;
        if (file.is_relative()) file = fs::path(c.file).parent_path() / file;
        ref = textureFile(file.lexically_normal().string(), c.file + ": " + at + ": ");
    };
    texture("albedo_texture", m.albedoTexture);
    // glTF's convention (scene/scene.h): roughness x G, metallic x B, linear data.
    texture("metallic_roughness_texture", m.metallicRoughnessTexture);
    // Emitted radiance = emission x texel (sRGB-decoded for integer images).
    texture("emission_texture", m.emissionTexture);
    if (j.contains("albedo")) {
        glm::dvec3 a = c.colour(j["albedo"], where + ".albedo");
        for (int k = 0; k < 3; ++k)
            if (!kAlbedoRange.admits(a[k]))
                c.fail(where + ".albedo", std::string("must be ") + kAlbedoRange.text);
        m.albedo = glm::vec3(a);
    }
    if (j.contains("emission")) {
        glm::dvec3 e = c.colour(j["emission"], where + ".emission");
        for (int k = 0; k < 3; ++k)
            if (!kEmissionRange.admits(e[k]))
                c.fail(where + ".emission", std::string("must be ") + kEmissionRange.text);
        m.emission = glm::vec3(e);
    }
}

// A parser callback that refuses a key given twice in one object: nlohmann keeps the last
// silently, so a scene edited by appending a key would bake with whichever came last.
json::parser_callback_t duplicateKeyCheck(const Ctx& c) {
    struct Frame {
        bool array = false;
        std::string where, lastKey;
        std::set<std::string> keys;
    };
    auto stack = std::make_shared<std::vector<Frame>>();
    return [c, stack](int, json::parse_event_t event, json& parsed) {
        using E = json::parse_event_t;
        switch (event) {
            case E::object_start:
            case E::array_start: {
                Frame f;
                f.array = event == E::array_start;
                if (stack->empty()) {
                    f.where = "top level";
                } else {
                    const Frame& up = stack->back();
                    f.where = up.array                  ? up.where + "[]"
                              : up.where == "top level" ? up.lastKey
                                                        : up.where + "." + up.lastKey;
                }
                stack->push_back(std::move(f));
                break;
            }
            case E::object_end:
            case E::array_end:
                if (!stack->empty()) stack->pop_back();
                break;
            case E::key: {
                Frame& f = stack->back();
                f.lastKey = parsed.get<std::string>();
                if (!f.keys.insert(f.lastKey).second)
                    c.fail(f.where, "duplicate key '" + f.lastKey + "' (only one may be given)");
                break;
            }
            default:
                break;
        }
        return true;
    };
}

// The optional "name" of a light (for messages).
std::string lightName(const Ctx& c, const json& light, const std::string& where) {
    if (!light.contains("name")) return {};
    if (!light["name"].is_string()) c.fail(where + ".name", "expected a string");
    std::string name = light["name"].get<std::string>();
    if (name.find('\0') != std::string::npos) c.fail(where + ".name", "contains a NUL character");
    return name;
}

glm::vec3 position(const Ctx& c, const json& j, const std::string& where) {
    const glm::dvec3 pos = c.vec3(j, where);
    for (int k = 0; k < 3; ++k)
        if (std::abs(pos[k]) > kMaxWorldCoordinate)
            c.fail(where,
                   std::string("must be within ") + kMaxWorldCoordinateText + " world units");
    return glm::vec3(pos);
}

glm::vec3 direction(const Ctx& c, const json& j, const std::string& where) {
    const glm::dvec3 d = c.vec3(j, where);
    const double len = glm::length(d);
    if (!(len > 0.0) || !std::isfinite(len)) c.fail(where, "must be a non-zero vector");
    return glm::vec3(d / len);
}

/// A non-negative colour (one number or three) at most @p limit, @p unit for the message.
// A light's amount in @p range (scene/material_ranges.h: Python checks the same), as given.
glm::vec3 amount(const Ctx& c, const json& j, const std::string& where, const ValueRange& range) {
    const glm::dvec3 v = c.colour(j, where);
    for (int k = 0; k < 3; ++k)
        if (!range.admits(v[k])) c.fail(where, std::string("must be ") + range.text);
    return glm::vec3(v);
}

double angleDeg(const Ctx& c, const json& j, const std::string& where) {
    const double a = c.number(j, where);
    if (!(a >= 0.0 && a <= 90.0)) c.fail(where, "must be in [0, 90] degrees");
    return a;
}

// spot_lights, directional_lights, area_lights and environment (docs/SCENE_FORMAT.md).
void parseOtherLights(const Ctx& c, const json& root, Scene& scene) {
    if (root.contains("spot_lights")) {
        const json& lights = root["spot_lights"];
        if (!lights.is_array()) c.fail("spot_lights", "expected an array");
        for (size_t i = 0; i < lights.size(); ++i) {
            const std::string where = "spot_lights[" + std::to_string(i) + "]";
            const json& j = lights[i];
            c.allowOnly(j, where,
                        {"name", "position", "direction", "intensity", "inner_angle_deg",
                         "outer_angle_deg", "blend", "radius", "soft_falloff"});
            if (!j.contains("position") || !j.contains("direction") || !j.contains("intensity"))
                c.fail(where, "needs 'position', 'direction' and 'intensity'");
            SpotLight l;
            l.name = lightName(c, j, where);
            l.position = position(c, j["position"], where + ".position");
            l.direction = direction(c, j["direction"], where + ".direction");
            l.intensity = amount(c, j["intensity"], where + ".intensity", kIntensityRange);
            // glTF's defaults: inner 0, outer pi/4.
            double inner = 0.0, outer = 45.0;
            if (j.contains("outer_angle_deg"))
                outer = angleDeg(c, j["outer_angle_deg"], where + ".outer_angle_deg");
            if (j.contains("inner_angle_deg"))
                inner = angleDeg(c, j["inner_angle_deg"], where + ".inner_angle_deg");
            if (!(outer > 0.0)) c.fail(where + ".outer_angle_deg", "must be > 0 degrees");
            if (inner > outer)
                c.fail(where + ".inner_angle_deg",
                       "must be at most outer_angle_deg (" + std::to_string(outer) + ")");
            l.innerAngle = float(glm::radians(inner));
            l.outerAngle = float(glm::radians(outer));
            if (l.innerAngle > l.outerAngle) l.innerAngle = l.outerAngle;  // float rounding only
            // Blender's spot blend: Blender's (Cycles') smoothstep edge instead of glTF's curve.
            if (j.contains("blend")) {
                if (j.contains("inner_angle_deg"))
                    c.fail(where + ".blend",
                           "give inner_angle_deg (glTF's edge) or blend (Blender's), not both");
                const double b = c.number(j["blend"], where + ".blend");
                if (!(b >= 0.0 && b <= 1.0))
                    c.fail(where + ".blend", "must be in [0, 1] (Blender's spot blend)");
                l.curve = SpotCurve::Blender;
                l.blend = float(b);
                l.innerAngle = float((1.0 - double(l.blend)) * double(l.outerAngle));
            }
            lightRadius(c, j, where, l);
            scene.spotLights.push_back(l);
        }
    }
    if (root.contains("directional_lights")) {
        const json& lights = root["directional_lights"];
        if (!lights.is_array()) c.fail("directional_lights", "expected an array");
        for (size_t i = 0; i < lights.size(); ++i) {
            const std::string where = "directional_lights[" + std::to_string(i) + "]";
            const json& j = lights[i];
            c.allowOnly(j, where, {"name", "direction", "irradiance", "angle_deg"});
            if (!j.contains("direction") || !j.contains("irradiance"))
                c.fail(where, "needs 'direction' and 'irradiance'");
            DirectionalLight l;
            l.name = lightName(c, j, where);
            l.direction = direction(c, j["direction"], where + ".direction");
            l.irradiance = amount(c, j["irradiance"], where + ".irradiance", kIrradianceRange);
            // Blender's sun angle: the disc's angular diameter.
            if (j.contains("angle_deg")) {
                const double a = c.number(j["angle_deg"], where + ".angle_deg");
                if (!(a >= 0.0 && a <= 180.0))
                    c.fail(where + ".angle_deg",
                           "must be in [0, 180] degrees (the sun's angular diameter)");
                l.angle = float(glm::radians(a));
            }
            scene.directionalLights.push_back(l);
        }
    }
    if (root.contains("area_lights")) {
        const json& lights = root["area_lights"];
        if (!lights.is_array()) c.fail("area_lights", "expected an array");
        for (size_t i = 0; i < lights.size(); ++i) {
            const std::string where = "area_lights[" + std::to_string(i) + "]";
            const json& j = lights[i];
            c.allowOnly(
                j, where,
                {"name", "position", "direction", "x_axis", "shape", "size", "size_y", "power"});
            if (!j.contains("position") || !j.contains("direction") || !j.contains("size") ||
                !j.contains("power"))
                c.fail(where, "needs 'position', 'direction', 'size' and 'power'");
            AreaLight l;
            l.name = lightName(c, j, where);
            l.position = position(c, j["position"], where + ".position");
            l.direction = direction(c, j["direction"], where + ".direction");
            // Blender's shapes; its default is the square.
            std::string shape = "square";
            if (j.contains("shape")) {
                if (!j["shape"].is_string()) c.fail(where + ".shape", "expected a string");
                shape = j["shape"].get<std::string>();
            }
            const bool twoSizes = shape == "rectangle" || shape == "ellipse";
            if (!twoSizes && shape != "square" && shape != "disk")
                c.fail(where + ".shape",
                       "must be \"square\", \"rectangle\", \"disk\" or \"ellipse\" (got \"" +
                           shape + "\")");
            l.shape =
                shape == "disk" || shape == "ellipse" ? AreaShape::Ellipse : AreaShape::Rectangle;
            auto size = [&](const char* key) {
                const double v = c.number(j[key], where + "." + key);
                if (!(v > 0.0 && v <= kMaxWorldCoordinate))
                    c.fail(where + "." + key, std::string("must be in (0, ") +
                                                  kMaxWorldCoordinateText + "] world units");
                return float(v);
            };
            l.sizeX = l.sizeY = size("size");
            if (twoSizes) {
                if (!j.contains("size_y"))
                    c.fail(where, (shape == "ellipse" ? "an " : "a ") + shape + " needs 'size_y'");
                l.sizeY = size("size_y");
            } else if (j.contains("size_y")) {
                c.fail(where + ".size_y",
                       (shape == "ellipse" ? "an " : "a ") + shape +
                           " has one size ('size'); size_y is for a rectangle or an ellipse");
            }
            // The local X fixes the shape's turn about its normal: needed but for a disk.
            if (j.contains("x_axis")) {
                const glm::vec3 x = direction(c, j["x_axis"], where + ".x_axis");
                if (std::abs(glm::dot(glm::dvec3(x), glm::dvec3(l.direction))) > 1e-3)
                    c.fail(where + ".x_axis", "must be perpendicular to 'direction'");
                l.xAxis = x;
            } else if (shape != "disk") {
                c.fail(where, (shape == "ellipse" ? "an " : "a ") + shape +
                                  " needs 'x_axis' (the direction of its local X, perpendicular to "
                                  "'direction')");
            } else {
                glm::vec3 t, b;
                orthonormalBasis(l.direction, t, b);
                l.xAxis = t;
            }
            l.power = amount(c, j["power"], where + ".power", kPowerRange);
            scene.areaLights.push_back(l);
        }
    }
    if (root.contains("environment")) {
        const json& j = root["environment"];
        c.allowOnly(j, "environment", {"radiance"});
        if (!j.contains("radiance")) c.fail("environment", "needs 'radiance'");
        scene.environment.radiance =
            amount(c, j["radiance"], "environment.radiance", kRadianceRange);
    }
}

}  // namespace

Scene loadSceneJson(const std::string& path) {
    Ctx c{path};
    json root;
    {
        std::ifstream in(path);
        if (!in) throw InputError(path + ": cannot open for reading");
        try {
            root = json::parse(in, duplicateKeyCheck(c));
        } catch (const json::exception& e) {
            // parse_error, and out_of_range for a number beyond double (found by fuzzing: '2e444').
            // nlohmann's message starts with "[json.exception.parse_error.101] "; keep the rest.
            std::string what = e.what();
            auto pos = what.find("] ");
            throw InputError(path + ": invalid JSON: " +
                             (pos == std::string::npos ? what : what.substr(pos + 2)));
        }
    }
    c.allowOnly(root, "top level",
                {"meshes", "point_lights", "spot_lights", "directional_lights", "area_lights",
                 "environment", "cameras", "meters_per_unit"});
    const fs::path dir = fs::path(path).parent_path();

    Scene scene;
    if (root.contains("meters_per_unit")) {
        scene.metersPerUnit = c.number(root["meters_per_unit"], "meters_per_unit");
        if (!(scene.metersPerUnit >= kMinMetersPerUnit && scene.metersPerUnit <= kMaxMetersPerUnit))
            c.fail("meters_per_unit", kMetersPerUnitRange);
    }
    if (!root.contains("meshes")) c.fail("top level", "missing key 'meshes'");
    const json& meshes = root["meshes"];
    if (!meshes.is_array()) c.fail("meshes", "expected an array");
    for (size_t i = 0; i < meshes.size(); ++i) {
        const std::string where = "meshes[" + std::to_string(i) + "]";
        const json& mj = meshes[i];
        c.allowOnly(mj, where, {"file", "transform", "material", "materials"});
        if (!mj.contains("file") || !mj["file"].is_string()) c.fail(where, "missing string 'file'");
        const std::string name = mj["file"].get<std::string>();
        // A C string ends there: the file opened would not be the one named.
        if (name.find('\0') != std::string::npos)
            c.fail(where + ".file", "contains a NUL character");
        if (name.empty()) c.fail(where + ".file", "is empty");
        fs::path file = name;
        if (file.is_relative()) file = dir / file;
        glm::dmat4 M(1.0);
        if (mj.contains("transform")) M = parseTransform(c, mj["transform"], where + ".transform");
        Scene part = importMesh(file.string(), M);
        if (mj.contains("material"))
            for (auto& m : part.materials) applyOverride(c, mj["material"], where + ".material", m);
        if (mj.contains("materials")) {
            const json& byName = mj["materials"];
            if (!byName.is_object()) c.fail(where + ".materials", "expected an object");
            for (auto it = byName.begin(); it != byName.end(); ++it) {
                bool found = false;
                for (auto& m : part.materials)
                    if (m.name == it.key()) {
                        applyOverride(c, it.value(), where + ".materials." + it.key(), m);
                        found = true;
                    }
                if (!found)
                    c.fail(where + ".materials",
                           "no material named '" + it.key() + "' in " + file.string());
            }
        }
        appendScene(scene, part);
    }

    if (root.contains("point_lights")) {
        const json& lights = root["point_lights"];
        if (!lights.is_array()) c.fail("point_lights", "expected an array");
        for (size_t i = 0; i < lights.size(); ++i) {
            const std::string where = "point_lights[" + std::to_string(i) + "]";
            c.allowOnly(lights[i], where, {"name", "position", "power", "radius", "soft_falloff"});
            if (!lights[i].contains("position") || !lights[i].contains("power"))
                c.fail(where, "needs 'position' and 'power'");
            PointLight l;
            const glm::dvec3 pos = c.vec3(lights[i]["position"], where + ".position");
            for (int k = 0; k < 3; ++k)
                if (std::abs(pos[k]) > kMaxWorldCoordinate)
                    c.fail(where + ".position", std::string("must be within ") +
                                                    kMaxWorldCoordinateText + " world units");
            l.position = glm::vec3(pos);
            l.power = amount(c, lights[i]["power"], where + ".power", kPowerRange);
            l.name = lightName(c, lights[i], where);
            lightRadius(c, lights[i], where, l);
            scene.pointLights.push_back(l);
        }
    }
    parseOtherLights(c, root, scene);

    if (root.contains("cameras")) {
        const json& cams = root["cameras"];
        if (!cams.is_array()) c.fail("cameras", "expected an array");
        for (size_t i = 0; i < cams.size(); ++i) {
            const std::string where = "cameras[" + std::to_string(i) + "]";
            c.allowOnly(cams[i], where, {"name", "eye", "target", "up", "fov"});
            if (!cams[i].contains("name") || !cams[i]["name"].is_string())
                c.fail(where, "missing string 'name'");
            Camera cam;
            cam.name = cams[i]["name"].get<std::string>();
            if (cam.name.find('\0') != std::string::npos)
                c.fail(where + ".name", "contains a NUL character");
            if (scene.findCamera(cam.name))
                c.fail(where, "duplicate camera name '" + cam.name + "'");
            if (!cams[i].contains("eye") || !cams[i].contains("target"))
                c.fail(where, "needs 'eye' and 'target'");
            cam.eye = glm::vec3(c.vec3(cams[i]["eye"], where + ".eye"));
            cam.target = glm::vec3(c.vec3(cams[i]["target"], where + ".target"));
            if (cams[i].contains("up")) cam.up = glm::vec3(c.vec3(cams[i]["up"], where + ".up"));
            if (cams[i].contains("fov")) {
                cam.fovDegrees = float(c.number(cams[i]["fov"], where + ".fov"));
                if (!fovProblem(cam.fovDegrees).empty())
                    c.fail(where + ".fov", fovProblem(cam.fovDegrees));
            }
            // The camera rules (eye = target, up, coordinates beyond 1e11), with from_arrays'
            // texts; the camera named by its place in the file and its name.
            const std::string problem = cameraProblem(cam);
            if (!problem.empty()) c.fail(where + " '" + cam.name + "'", problem);
            scene.cameras.push_back(cam);
        }
    }
    return scene;
}

}  // namespace vdb_bake
