// Spot, directional and environment lights and glTF cameras: from JSON scenes and from glTF
// files (KHR_lights_punctual, node hierarchies, photometric units), their powers, their photon
// emission, and the errors by message.
#include <cmath>
#include <string>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test_util.h"
#include "vdb_bake/render/camera.h"
#include "vdb_bake/scene/gltf_lights.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/scene/lights.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string loadError(const std::string& path) {
    try {
        loadScene(path);
    } catch (const InputError& e) {
        return e.what();
    }
    ADD_FAILURE() << "loadScene(" << path << ") did not throw InputError";
    return "";
}

std::string base64(const void* data, size_t n) {
    static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    const auto* b = static_cast<const unsigned char*>(data);
    std::string out;
    for (size_t i = 0; i < n; i += 3) {
        const uint32_t v = uint32_t(b[i]) << 16 | (i + 1 < n ? uint32_t(b[i + 1]) << 8 : 0u) |
                           (i + 2 < n ? uint32_t(b[i + 2]) : 0u);
        out += k[(v >> 18) & 63];
        out += k[(v >> 12) & 63];
        out += i + 1 < n ? k[(v >> 6) & 63] : '=';
        out += i + 2 < n ? k[v & 63] : '=';
    }
    return out;
}

// A glTF with one triangle (node "Mesh") and @p nodes / @p lights / @p cameras spliced in:
// nodes are appended after the mesh node (index 0); @p rootNodes lists the scene's roots
// besides 0.
std::string gltf(const std::string& nodes, const std::string& rootNodes, const std::string& lights,
                 const std::string& cameras) {
    const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    return R"({
      "asset": {"version": "2.0"},
      "extensionsUsed": ["KHR_lights_punctual"],
      "extensions": {"KHR_lights_punctual": {"lights": [)" + lights + R"(]}},
      "cameras": [)" + cameras + R"(],
      "scene": 0, "scenes": [{"nodes": [0)" + rootNodes + R"(]}],
      "nodes": [{"name": "Mesh", "mesh": 0})" + nodes + R"(],
      "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
      "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                     "min": [0, 0, 0], "max": [1, 1, 0]}],
      "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}],
      "buffers": [{"byteLength": 36, "uri": "data:application/octet-stream;base64,)" +
           base64(pos, sizeof pos) + R"("}]
    })";
}

// The rig of every glTF test: node 1 "Rig" at (1, 2, 3) turned +90 degrees about +Y (local x
// -> world -z, local z -> world x) holds a point light 1 up, a spot 2 along local z aimed down
// (-90 degrees about X: local -Z -> -Y), a sun along the rig's -Z (world -X) and a camera 5
// along local z; node 6, a second root at (10, 0, 0), shows the point light again.
const char* kRigNodes = R"(,
      {"name": "Rig", "translation": [1, 2, 3], "rotation": [0, 0.70710678, 0, 0.70710678],
       "children": [2, 3, 4, 5]},
      {"name": "PointNode", "translation": [0, 1, 0], "extensions": {"KHR_lights_punctual": {"light": 0}}},
      {"name": "SpotNode", "translation": [0, 0, 2], "rotation": [-0.70710678, 0, 0, 0.70710678],
       "extensions": {"KHR_lights_punctual": {"light": 1}}},
      {"name": "SunNode", "extensions": {"KHR_lights_punctual": {"light": 2}}},
      {"name": "CamNode", "translation": [0, 0, 5], "camera": 0},
      {"name": "PointAgain", "matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 10,0,0,1],
       "extensions": {"KHR_lights_punctual": {"light": 0}}})";
// 683 cd = 1 W/sr; 683 lux = 1 W/m^2.
const char* kRigLights = R"(
      {"name": "bulb", "type": "point", "color": [1, 0.5, 0.25], "intensity": 683},
      {"type": "spot", "intensity": 1366, "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.4}},
      {"name": "sun", "type": "directional", "color": [1, 1, 0.5], "intensity": 2049})";
const char* kRigCamera = R"({"name": "CamData", "type": "perspective",
      "perspective": {"yfov": 0.6, "aspectRatio": 1.5, "znear": 0.1}})";

void expectNear(const glm::vec3& a, const glm::vec3& b, float tol, const char* what) {
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(a[k], b[k], tol) << what << " [" << k << "]";
}

TEST(LightImport, GltfLightsAndCameraWithNodeTransformsAndPhotometricUnits) {
    test::TempDir dir;
    const std::string p = dir.write("rig.gltf", gltf(kRigNodes, ", 1, 6", kRigLights, kRigCamera));
    const Scene s = loadScene(p);
    EXPECT_EQ(s.metersPerUnit, 1.0);  // glTF is in metres
    // Two nodes show light 0: two point lights (Assimp would give one).
    ASSERT_EQ(s.pointLights.size(), 2u);
    expectNear(s.pointLights[0].position, {1, 3, 3}, 1e-5f, "point position");
    expectNear(s.pointLights[1].position, {10, 0, 0}, 1e-5f, "second point position");
    // 683 cd = 1 W/sr = 4 pi W per unit colour.
    expectNear(s.pointLights[0].power, glm::vec3(1, 0.5f, 0.25f) * float(4 * kPi), 1e-4f, "point power");
    EXPECT_EQ(s.pointLights[0].name, "bulb");

    ASSERT_EQ(s.spotLights.size(), 1u);
    const SpotLight& spot = s.spotLights[0];
    EXPECT_EQ(spot.name, "SpotNode");  // unnamed light: its node's name
    expectNear(spot.position, {3, 2, 3}, 1e-5f, "spot position");
    expectNear(spot.direction, {0, -1, 0}, 1e-5f, "spot direction");
    expectNear(spot.intensity, glm::vec3(2.f), 1e-5f, "spot intensity W/sr");
    EXPECT_FLOAT_EQ(spot.innerAngle, 0.2f);
    EXPECT_FLOAT_EQ(spot.outerAngle, 0.4f);

    ASSERT_EQ(s.directionalLights.size(), 1u);
    expectNear(s.directionalLights[0].direction, {-1, 0, 0}, 1e-5f, "sun direction");
    expectNear(s.directionalLights[0].irradiance, {3, 3, 1.5f}, 1e-5f, "sun irradiance W/m^2");

    ASSERT_EQ(s.cameras.size(), 1u);
    const Camera& c = s.cameras[0];
    EXPECT_EQ(c.name, "CamNode");  // the node's name, as Blender's outliner shows the object
    expectNear(c.eye, {6, 2, 3}, 1e-5f, "camera eye");
    expectNear(glm::normalize(c.target - c.eye), {-1, 0, 0}, 1e-5f, "camera look");
    expectNear(c.up, {0, 1, 0}, 1e-5f, "camera up");
    EXPECT_NEAR(c.fovDegrees, 0.6 * 180 / kPi, 1e-4);
    EXPECT_EQ(c.fovAxis, FovAxis::Vertical);
    EXPECT_FLOAT_EQ(c.aspectRatio, 1.5f);
}

TEST(LightImport, GltfYfovSpansTheImageHeightInPortraitAndLandscape) {
    // A vertical fov keeps the height's angle whatever the aspect; the shorter-axis rule of a
    // JSON camera would put it on the width of a portrait image.
    Camera c;
    c.eye = glm::vec3(0.f);
    c.target = glm::vec3(0, 0, -1);
    c.fovDegrees = 60.f;
    c.fovAxis = FovAxis::Vertical;
    for (auto [w, h] : {std::pair{300, 200}, std::pair{200, 300}}) {
        const PinholeCamera cam(c, w, h);
        const glm::vec3 top = cam.direction(float(w) / 2, 0.f);    // top edge, centre column
        const glm::vec3 left = cam.direction(0.f, float(h) / 2);   // left edge, centre row
        EXPECT_NEAR(std::atan2(top.y, -top.z), kPi / 6, 1e-5) << w << "x" << h;
        EXPECT_NEAR(std::atan2(std::abs(left.x), -left.z), std::atan(std::tan(kPi / 6) * w / h), 1e-5)
            << w << "x" << h;
    }
    c.fovAxis = FovAxis::Shorter;
    const PinholeCamera portrait(c, 200, 300);
    const glm::vec3 left = portrait.direction(0.f, 150.f);
    EXPECT_NEAR(std::atan2(std::abs(left.x), -left.z), kPi / 6, 1e-5);
}

TEST(LightImport, JsonSceneTransformsGltfLightsAndCameras) {
    test::TempDir dir;
    dir.write("rig.gltf", gltf(kRigNodes, ", 1", kRigLights, kRigCamera));
    const Scene s = loadScene(dir.write("s.json", R"({"meshes": [{"file": "rig.gltf",
        "transform": {"translate": [0, 0, 100]}}]})"));
    ASSERT_EQ(s.pointLights.size(), 1u);
    expectNear(s.pointLights[0].position, {1, 3, 103}, 1e-4f, "point");
    expectNear(s.spotLights[0].position, {3, 2, 103}, 1e-4f, "spot");
    expectNear(s.directionalLights[0].direction, {-1, 0, 0}, 1e-5f, "sun");
    expectNear(s.cameras[0].eye, {6, 2, 103}, 1e-4f, "camera");
}

TEST(LightImport, GltfErrorsNameTheLight) {
    test::TempDir dir;
    auto err = [&](const std::string& lights, const std::string& cameras = "") {
        const std::string nodes = R"(, {"name": "N", "extensions": {"KHR_lights_punctual": {"light": 0}})" +
                                  std::string(cameras.empty() ? "" : R"(, "camera": 0)") + "}";
        return loadError(dir.write("e.gltf", gltf(nodes, ", 1", lights, cameras)));
    };
    const std::string p = dir.path("e.gltf");
    EXPECT_EQ(err(R"({"name": "panel", "type": "area", "intensity": 5})"),
              p + ": light 'panel' has type 'area', which vdb_bake does not support "
                  "(KHR_lights_punctual: point, spot, directional)");
    EXPECT_EQ(err(R"({"type": "point", "intensity": -1})"), p + ": light 'N': intensity must be >= 0");
    EXPECT_EQ(err(R"({"type": "spot", "spot": {"innerConeAngle": 0.5, "outerConeAngle": 0.3}})"),
              p + ": light 'N': cone angles innerConeAngle 0.500000, outerConeAngle 0.300000 are not "
                  "0 <= inner <= outer <= pi/2");
    EXPECT_EQ(err(R"({"type": "spot", "spot": {"outerConeAngle": 2}})"),
              p + ": light 'N': cone angles innerConeAngle 0.000000, outerConeAngle 2.000000 are not "
                  "0 <= inner <= outer <= pi/2");
    EXPECT_EQ(err(R"({"type": "point", "color": [1, "red", 1]})"), p + ": light 'N'.color is not a number");
    // Hostile magnitudes: beyond a double (refused by the JSON reader itself, before Assimp,
    // whose message was "No suitable reader found"), and beyond a float once converted to watts.
    EXPECT_EQ(err(R"({"type": "point", "intensity": 1e400})"),
              p + ": invalid glTF JSON: number overflow parsing '1e400'");
    EXPECT_EQ(err(R"({"type": "point", "intensity": 1e300})"),
              p + ": point light 0 'N': power inf is not in [0, 1e+30] W");
    EXPECT_EQ(err(R"({"type": "directional", "intensity": 1e35})"),
              p + ": directional light 0 'N': irradiance 1.46e+32 is not in [0, 1e+30] W/m^2");
    EXPECT_EQ(err(R"({"type": "point"})", R"({"type": "perspective", "perspective": {"yfov": 4}})"),
              p + ": camera 'N': yfov 4 rad (229.183121 degrees) is not in (0, pi) rad, (0, 180) degrees");
    // In (0, pi) as a double, but 180 and 0 degrees as the float the camera keeps (before, the
    // render refused them as "--fov: must be in (0, 180)" although no --fov was given).
    EXPECT_EQ(err(R"({"type": "point"})", R"({"type": "perspective", "perspective": {"yfov": 3.1415926}})"),
              p + ": camera 'N': yfov 3.1415926000000001 rad (180 degrees) is not in (0, pi) rad, (0, 180) degrees");
    EXPECT_EQ(err(R"({"type": "point"})", R"({"type": "perspective", "perspective": {"yfov": 1e-300}})"),
              p + ": camera 'N': yfov 1e-300 rad (0 degrees) is not in (0, pi) rad, (0, 180) degrees");
    // An orthographic camera is skipped, and said so (the scene job prints the note).
    const std::string ortho = dir.write("o.gltf", gltf(R"(, {"name": "Top", "camera": 0})", ", 1",
        R"({"type": "point"})", R"({"type": "orthographic", "orthographic": {"xmag": 1, "ymag": 1, "znear": 0, "zfar": 9}})"));
    const Scene s = loadScene(ortho);
    EXPECT_TRUE(s.cameras.empty());
    ASSERT_EQ(s.importNotes.size(), 1u);
    EXPECT_EQ(s.importNotes[0], ortho + ": camera 'Top' (type 'orthographic') skipped: vdb_bake renders "
                                        "perspective cameras only");
    // A node that is its own ancestor.
    const std::string cyc = dir.write("c.gltf", gltf(R"(, {"name": "A", "children": [2]}, {"name": "B", "children": [1]})",
                                                      ", 1", R"({"type": "point"})", ""));
    EXPECT_EQ(loadError(cyc), cyc + ": nodes[1]: the node hierarchy has a cycle");
}

TEST(LightImport, JsonSpotDirectionalEnvironment) {
    test::TempDir dir;
    dir.write("t.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    const Scene s = loadScene(dir.write("s.json", R"({"meshes": [{"file": "t.obj"}],
      "spot_lights": [{"name": "key", "position": [0, 0, 2], "direction": [0, 0, -3], "intensity": [1, 2, 3],
                       "inner_angle_deg": 20, "outer_angle_deg": 30}],
      "directional_lights": [{"direction": [0, -1, -1], "irradiance": 5}],
      "environment": {"radiance": [0.1, 0.2, 0.3]}})"));
    ASSERT_EQ(s.spotLights.size(), 1u);
    EXPECT_EQ(s.spotLights[0].name, "key");
    expectNear(s.spotLights[0].direction, {0, 0, -1}, 1e-6f, "spot direction normalised");
    expectNear(s.spotLights[0].intensity, {1, 2, 3}, 0.f, "spot intensity");
    EXPECT_NEAR(s.spotLights[0].innerAngle, 20 * kPi / 180, 1e-6);
    EXPECT_NEAR(s.spotLights[0].outerAngle, 30 * kPi / 180, 1e-6);
    ASSERT_EQ(s.directionalLights.size(), 1u);
    expectNear(s.directionalLights[0].direction, {0, -float(std::sqrt(0.5)), -float(std::sqrt(0.5))}, 1e-6f, "sun");
    expectNear(s.directionalLights[0].irradiance, glm::vec3(5.f), 0.f, "sun irradiance");
    expectNear(s.environment.radiance, {0.1f, 0.2f, 0.3f}, 0.f, "sky");
    // Light powers: spot I * 2 pi [(1 - cos 20) + (cos 20 - cos 30) / 3]; sun E * pi R^2;
    // sky L * 4 pi^2 R^2 (R: the bounding sphere of the one triangle, metres).
    const double R = boundingSphere(s).radius;
    EXPECT_NEAR(R, 0.5 * std::sqrt(2.0) * 1.001, 1e-9);
    const double ci = std::cos(20 * kPi / 180), co = std::cos(30 * kPi / 180);
    const double spotW = 2 * kPi * ((1 - ci) + (ci - co) / 3);
    const glm::dvec3 total = totalEmittedPower(s);
    const double expected0 = 1 * spotW + 5 * kPi * R * R + 0.1 * 4 * kPi * kPi * R * R;
    EXPECT_NEAR(total.x, expected0, 1e-6 * expected0);  // the scene holds the angles as float
    const LightSet lights(s);
    EXPECT_NEAR(lights.totalPower().x, expected0, 1e-6 * expected0);
    ASSERT_EQ(lights.lights().size(), 3u);
}

TEST(LightImport, JsonLightErrors) {
    test::TempDir dir;
    dir.write("t.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    auto err = [&](const std::string& lights) {
        return loadError(dir.write("s.json", R"({"meshes": [{"file": "t.obj"}], )" + lights + "}"));
    };
    const std::string p = dir.path("s.json");
    EXPECT_EQ(err(R"("spot_lights": [{"position": [0, 0, 1], "intensity": 1}])"),
              p + ": spot_lights[0]: needs 'position', 'direction' and 'intensity'");
    EXPECT_EQ(err(R"("spot_lights": [{"position": [0, 0, 1], "direction": [0, 0, 0], "intensity": 1}])"),
              p + ": spot_lights[0].direction: must be a non-zero vector");
    EXPECT_EQ(err(R"("spot_lights": [{"position": [0, 0, 1], "direction": [0, 0, -1], "intensity": -1}])"),
              p + ": spot_lights[0].intensity: must be an intensity in [0, 1e+30] W/sr");
    EXPECT_EQ(err(R"("spot_lights": [{"position": [0, 0, 1], "direction": [0, 0, -1], "intensity": 1, "outer_angle_deg": 100}])"),
              p + ": spot_lights[0].outer_angle_deg: must be in [0, 90] degrees");
    EXPECT_EQ(err(R"("spot_lights": [{"position": [0, 0, 1], "direction": [0, 0, -1], "intensity": 1, "inner_angle_deg": 50}])"),
              p + ": spot_lights[0].inner_angle_deg: must be at most outer_angle_deg (45.000000)");
    EXPECT_EQ(err(R"("spot_lights": [{"position": [0, 0, 1], "direction": [0, 0, -1], "intensity": 1, "cone": 5}])"),
              p + ": spot_lights[0]: unknown key 'cone'");
    EXPECT_EQ(err(R"("directional_lights": [{"direction": [0, -1, 0]}])"),
              p + ": directional_lights[0]: needs 'direction' and 'irradiance'");
    EXPECT_EQ(err(R"("directional_lights": [{"direction": [0, -1, 0], "irradiance": 2e30}])"),
              p + ": directional_lights[0].irradiance: must be an irradiance in [0, 1e+30] W/m^2");
    EXPECT_EQ(err(R"("environment": {"radiance": [1, -1, 1]})"), p + ": environment.radiance: must be a radiance in [0, 1e+30] W/(sr m^2)");
    EXPECT_EQ(err(R"("environment": {"colour": 1})"), p + ": environment: unknown key 'colour'");
    EXPECT_EQ(err(R"("environment": 1)"), p + ": environment: expected an object");
}

TEST(LightImport, SceneLimitsNameTheLight) {
    Scene s = test::makeScene({{glm::vec3(0, 0, 0), glm::vec3(1, 0, 0), glm::vec3(0, 1, 0)}});
    s.sourcePath = "mem.json";
    auto err = [&](const Scene& scene) {
        try {
            checkSceneLimits(scene);
        } catch (const InputError& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    Scene a = s;
    a.spotLights.push_back({"key", glm::vec3(0, 0, 1), glm::vec3(0, 0, -1), glm::vec3(NAN), 0.1f, 0.2f});
    EXPECT_EQ(err(a), "mem.json: spot light 0 'key': intensity nan is not in [0, 1e+30] W/sr");
    Scene b = s;
    b.spotLights.push_back({"", glm::vec3(0, 0, 1), glm::vec3(0, 0, -1), glm::vec3(1), 0.3f, 0.2f});
    EXPECT_EQ(err(b), "mem.json: spot light 0: cone angles inner 0.3, outer 0.2 rad are not 0 <= inner <= "
                      "outer <= pi/2, outer > 0");
    Scene c = s;
    c.directionalLights.push_back({"sun", glm::vec3(0.f), glm::vec3(1)});
    EXPECT_EQ(err(c), "mem.json: directional light 0 'sun': direction is zero");
    Scene d = s;
    d.environment.radiance = glm::vec3(1, INFINITY, 1);
    EXPECT_EQ(err(d), "mem.json: environment: radiance inf is not in [0, 1e+30] W/(sr m^2)");
    Scene e = s;
    e.directionalLights.push_back({"", glm::vec3(0, -1, 0), glm::vec3(1e29f)});
    e.metersPerUnit = 1e6;  // the sun's power through the bounding sphere passes the total limit
    EXPECT_NE(err(e).find("mem.json: the lights emit "), std::string::npos) << err(e);
}

TEST(LightImport, SpotPhotonsFollowTheFalloff) {
    // Photon directions from a spot: the share inside the inner cone is its part of the power,
    // (1 - ci) / ((1 - ci) + (ci - co) / 3); none beyond the outer cone; within [co, ci] the
    // cosine has density ((mu - co) / (ci - co))^2, so the mean of t = (mu - co) / (ci - co)
    // there is 3/4. 200000 photons: 1 sigma of the share ~0.0011, of the mean t ~0.0009.
    Scene s = test::makeScene({{glm::vec3(0, 0, 0), glm::vec3(1, 0, 0), glm::vec3(0, 1, 0)}});
    const float inner = 0.3f, outer = 0.6f;
    s.spotLights.push_back({"", glm::vec3(0, 0, 1), glm::vec3(0, 0.6f, -0.8f), glm::vec3(1), inner, outer});
    const LightSet lights(s);
    const double ci = std::cos(inner), co = std::cos(outer);
    const double shareInner = (1 - ci) / ((1 - ci) + (ci - co) / 3);
    Rng rng(3, 0);
    const int n = 200000;
    int innerCount = 0, rampCount = 0, beyond = 0;
    double tSum = 0;
    for (int i = 0; i < n; ++i) {
        const LightSet::Emission e = lights.emit(rng);
        const double mu = glm::dot(glm::dvec3(e.direction), glm::dvec3(0, 0.6, -0.8));
        if (mu >= ci) ++innerCount;
        else if (mu >= co - 1e-6) {
            ++rampCount;
            tSum += (mu - co) / (ci - co);
        } else ++beyond;
        EXPECT_EQ(e.origin, glm::vec3(0, 0, 1));
    }
    EXPECT_EQ(beyond, 0);
    EXPECT_NEAR(double(innerCount) / n, shareInner, 0.005);
    EXPECT_NEAR(tSum / rampCount, 0.75, 0.004);
}

TEST(LightImport, BlenderSpotPhotonsFollowTheSmoothstep) {
    // Blender's curve (Cycles' spot_light_attenuation): falloff smoothstep((mu - co) / w), w =
    // (1 - co) x blend. The flat part [co + w, 1] has weight 1 - co - w, the band w / 2 (the
    // smoothstep's mean is 1/2); within the band t = (mu - co) / w has density 2 (3t^2 - 2t^3),
    // mean 2 (3/4 - 2/5) = 0.7, sigma 0.208. 200000 photons: 1 sigma of the share ~0.0011, of
    // the band's mean t ~0.001 (>= 40000 in the band).
    Scene s = test::makeScene({{glm::vec3(0, 0, 0), glm::vec3(1, 0, 0), glm::vec3(0, 1, 0)}});
    SpotLight spot{"", glm::vec3(0, 0, 1), glm::vec3(0, 0.6f, -0.8f), glm::vec3(1), 0.f, 0.6f};
    spot.curve = SpotCurve::Blender;
    spot.blend = 0.7f;
    s.spotLights.push_back(spot);
    const LightSet lights(s);
    const double co = std::cos(0.6f), w = (1 - co) * 0.7f;
    const double shareFlat = (1 - co - w) / ((1 - co - w) + w / 2);
    // Its power: I x 2 pi [(1 - co - w) + w / 2].
    EXPECT_NEAR(lights.totalPower().x, 2 * kPi * ((1 - co - w) + w / 2), 1e-6);
    Rng rng(3, 0);
    const int n = 200000;
    int flat = 0, band = 0, beyond = 0;
    double tSum = 0;
    for (int i = 0; i < n; ++i) {
        const LightSet::Emission e = lights.emit(rng);
        const double mu = glm::dot(glm::dvec3(e.direction), glm::dvec3(0, 0.6, -0.8));
        if (mu >= co + w) ++flat;
        else if (mu >= co - 1e-6) {
            ++band;
            tSum += (mu - co) / w;
        } else ++beyond;
    }
    EXPECT_EQ(beyond, 0);
    EXPECT_GT(band, 40000);
    EXPECT_NEAR(double(flat) / n, shareFlat, 0.005);
    EXPECT_NEAR(tSum / band, 0.7, 0.004);
}

// A glTF written by Blender's exporter (asset.generator "Khronos glTF Blender I/O ...") gets
// Blender's spot curve back, blend = 1 - inner / outer; any other keeps glTF's.
TEST(LightImport, BlenderExportedSpotsGetBlendersCurve) {
    test::TempDir dir;
    const std::string lights = R"({"type": "spot", "intensity": 683,
        "spot": {"innerConeAngle": 0.42, "outerConeAngle": 0.6}})";
    const std::string nodes = R"(, {"name": "S", "extensions": {"KHR_lights_punctual": {"light": 0}}})";
    std::string text = gltf(nodes, ", 1", lights, "");
    const Scene other = loadScene(dir.write("other.gltf", text));
    ASSERT_EQ(other.spotLights.size(), 1u);
    EXPECT_EQ(other.spotLights[0].curve, SpotCurve::Gltf);
    const std::string asset = R"("asset": {"version": "2.0"})";
    text.replace(text.find(asset), asset.size(),
                 R"("asset": {"version": "2.0", "generator": "Khronos glTF Blender I/O v4.5.48"})");
    const Scene blender = loadScene(dir.write("blender.gltf", text));
    ASSERT_EQ(blender.spotLights.size(), 1u);
    EXPECT_EQ(blender.spotLights[0].curve, SpotCurve::Blender);
    EXPECT_NEAR(blender.spotLights[0].blend, 0.3f, 1e-6f);
    EXPECT_FLOAT_EQ(blender.spotLights[0].outerAngle, 0.6f);
    EXPECT_NE(blender.contentHash(), other.contentHash());
}

TEST(LightImport, JsonSpotBlend) {
    test::TempDir dir;
    dir.write("t.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    const auto scene = [&](const std::string& spot) {
        return dir.write("s.json", R"({"meshes": [{"file": "t.obj"}], "spot_lights": [{"position": [0, 0, 2],
            "direction": [0, 0, -1], "intensity": 1, "outer_angle_deg": 40)" + spot + "}]}");
    };
    const Scene s = loadScene(scene(R"(, "blend": 0.25)"));
    EXPECT_EQ(s.spotLights[0].curve, SpotCurve::Blender);
    EXPECT_FLOAT_EQ(s.spotLights[0].blend, 0.25f);
    EXPECT_NEAR(s.spotLights[0].innerAngle, 0.75 * 40 * kPi / 180, 1e-6);
    const std::string p = dir.path("s.json");
    EXPECT_EQ(loadError(scene(R"(, "blend": 1.5)")), p + ": spot_lights[0].blend: must be in [0, 1] (Blender's spot blend)");
    EXPECT_EQ(loadError(scene(R"(, "blend": 0.2, "inner_angle_deg": 10)")),
              p + ": spot_lights[0].blend: give inner_angle_deg (glTF's edge) or blend (Blender's), not both");
    EXPECT_EQ(loadError(scene(R"(, "blend": "soft")")), p + ": spot_lights[0].blend: expected a number");
}

TEST(LightImport, JsonAreaLights) {
    test::TempDir dir;
    dir.write("t.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    const Scene s = loadScene(dir.write("s.json", R"({"meshes": [{"file": "t.obj"}], "area_lights": [
      {"name": "key", "position": [0, 0, 2], "direction": [0, 0, -2], "x_axis": [0, 3, 0],
       "shape": "rectangle", "size": 2, "size_y": 0.5, "power": [10, 20, 30]},
      {"position": [1, 0, 2], "direction": [0, -1, 0], "x_axis": [1, 0, 0], "size": 0.5, "power": 4},
      {"position": [0, 1, 2], "direction": [1, 0, 0], "shape": "disk", "size": 1, "power": 1},
      {"position": [0, 1, 3], "direction": [1, 0, 0], "x_axis": [0, 0, 1], "shape": "ellipse",
       "size": 1, "size_y": 2, "power": 2}]})"));
    ASSERT_EQ(s.areaLights.size(), 4u);
    const AreaLight& a = s.areaLights[0];
    EXPECT_EQ(a.name, "key");
    EXPECT_EQ(a.shape, AreaShape::Rectangle);
    expectNear(a.direction, {0, 0, -1}, 1e-6f, "direction normalised");
    expectNear(a.xAxis, {0, 1, 0}, 1e-6f, "x axis normalised");
    EXPECT_EQ(a.sizeX, 2.f);
    EXPECT_EQ(a.sizeY, 0.5f);
    expectNear(a.power, {10, 20, 30}, 0.f, "power");
    // The default shape is Blender's square; a disk's turn about its normal does not matter.
    EXPECT_EQ(s.areaLights[1].shape, AreaShape::Rectangle);
    EXPECT_EQ(s.areaLights[1].sizeY, 0.5f);
    EXPECT_EQ(s.areaLights[2].shape, AreaShape::Ellipse);
    EXPECT_EQ(s.areaLights[2].sizeY, 1.f);
    EXPECT_NEAR(glm::dot(s.areaLights[2].xAxis, s.areaLights[2].direction), 0.f, 1e-6f);
    EXPECT_NEAR(s.areaLights[3].area(), kPi / 4 * 2, 1e-6);
    // The total power is the lights' own: an area light emits all of it.
    EXPECT_NEAR(totalEmittedPower(s).x, 10 + 4 + 1 + 2, 1e-9);
    const LightSet lights(s);
    EXPECT_NEAR(lights.totalPower().z, 30 + 4 + 1 + 2, 1e-5);
    // Local Y = Z x X with Z = -direction (Blender's axes): for the first, (0, 0, 1) x (0, 1, 0).
    expectNear(lights.lights()[0].halfY, {-0.25f, 0, 0}, 1e-6f, "half size along local Y");

    auto err = [&](const std::string& light) {
        return loadError(dir.write("e.json", R"({"meshes": [{"file": "t.obj"}], "area_lights": [)" + light + "]}"));
    };
    const std::string p = dir.path("e.json");
    EXPECT_EQ(err(R"({"position": [0, 0, 1], "direction": [0, 0, -1], "size": 1})"),
              p + ": area_lights[0]: needs 'position', 'direction', 'size' and 'power'");
    EXPECT_EQ(err(R"({"position": [0, 0, 1], "direction": [0, 0, -1], "size": 1, "power": 1})"),
              p + ": area_lights[0]: a square needs 'x_axis' (the direction of its local X, perpendicular to 'direction')");
    EXPECT_EQ(err(R"({"position": [0, 0, 1], "direction": [0, 0, -1], "x_axis": [1, 0, 1], "size": 1, "power": 1})"),
              p + ": area_lights[0].x_axis: must be perpendicular to 'direction'");
    EXPECT_EQ(err(R"({"position": [0, 0, 1], "direction": [0, 0, -1], "shape": "triangle", "size": 1, "power": 1})"),
              p + ": area_lights[0].shape: must be \"square\", \"rectangle\", \"disk\" or \"ellipse\" (got \"triangle\")");
    EXPECT_EQ(err(R"({"position": [0, 0, 1], "direction": [0, 0, -1], "shape": "rectangle", "x_axis": [1, 0, 0], "size": 1, "power": 1})"),
              p + ": area_lights[0]: a rectangle needs 'size_y'");
    EXPECT_EQ(err(R"({"position": [0, 0, 1], "direction": [0, 0, -1], "shape": "disk", "size": 1, "size_y": 2, "power": 1})"),
              p + ": area_lights[0].size_y: a disk has one size ('size'); size_y is for a rectangle or an ellipse");
    EXPECT_EQ(err(R"({"position": [0, 0, 1], "direction": [0, 0, -1], "shape": "disk", "size": 0, "power": 1})"),
              p + ": area_lights[0].size: must be in (0, 1e11] world units");
    EXPECT_EQ(err(R"({"position": [0, 0, 1], "direction": [0, 0, -1], "shape": "disk", "size": 1, "power": -2})"),
              p + ": area_lights[0].power: must be a power in [0, 1e+30] W");
    EXPECT_EQ(err(R"({"position": [0, 0, 1], "direction": [0, 0, -1], "shape": "disk", "size": 1, "power": 1, "spread": 90})"),
              p + ": area_lights[0]: unknown key 'spread'");
    // From memory (Scene.from_arrays, importers): the scene's limits name the light.
    Scene m = test::makeScene({{glm::vec3(0, 0, 0), glm::vec3(1, 0, 0), glm::vec3(0, 1, 0)}});
    m.sourcePath = "mem.json";
    AreaLight bad;
    bad.name = "panel";
    bad.power = glm::vec3(1.f);
    bad.xAxis = glm::vec3(0, 0, 1);  // along the default direction (0, 0, -1)
    m.areaLights.push_back(bad);
    try {
        checkSceneLimits(m);
        ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()),
                  "mem.json: area light 0 'panel': x axis must be a non-zero vector perpendicular to the direction");
    }
    m.areaLights[0].xAxis = glm::vec3(1, 0, 0);
    m.areaLights[0].sizeY = NAN;
    try {
        checkSceneLimits(m);
        ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()), "mem.json: area light 0 'panel': size nan is not in (0, 1e11] world units");
    }
}

TEST(LightImport, JsonSunAngle) {
    test::TempDir dir;
    dir.write("t.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    const auto scene = [&](const std::string& angle) {
        return dir.write("s.json", R"({"meshes": [{"file": "t.obj"}], "directional_lights": [
            {"direction": [0, 0, -1], "irradiance": 2)" + angle + "}]}");
    };
    const Scene parallel = loadScene(scene(""));
    const Scene disc = loadScene(scene(R"(, "angle_deg": 11.4)"));
    EXPECT_EQ(parallel.directionalLights[0].angle, 0.f);
    EXPECT_NEAR(disc.directionalLights[0].angle, 11.4 * kPi / 180, 1e-6);
    EXPECT_NE(parallel.contentHash(), disc.contentHash());
    EXPECT_EQ(parallel.contentHash(), loadScene(scene(R"(, "angle_deg": 0)")).contentHash());
    const std::string p = dir.path("s.json");
    EXPECT_EQ(loadError(scene(R"(, "angle_deg": 190)")),
              p + ": directional_lights[0].angle_deg: must be in [0, 180] degrees (the sun's angular diameter)");
    EXPECT_EQ(loadError(scene(R"(, "angle_deg": "wide")")), p + ": directional_lights[0].angle_deg: expected a number");
}

TEST(LightImport, JsonLightRadius) {
    // Blender's radius and soft falloff on point and spot lights; a light without them hashes
    // as before they existed.
    test::TempDir dir;
    dir.write("t.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    const auto scene = [&](const std::string& point, const std::string& spot) {
        return dir.write("s.json", R"({"meshes": [{"file": "t.obj"}], "point_lights": [
            {"position": [0, 0, 1], "power": 5)" + point + R"(}], "spot_lights": [
            {"position": [0, 0, 2], "direction": [0, 0, -1], "intensity": 1)" + spot + "}]}");
    };
    const Scene plain = loadScene(scene("", ""));
    EXPECT_EQ(plain.pointLights[0].radius, 0.f);
    EXPECT_TRUE(plain.pointLights[0].softFalloff);
    const Scene round = loadScene(scene(R"(, "radius": 0.25, "soft_falloff": false)", R"(, "radius": 0.1)"));
    EXPECT_EQ(round.pointLights[0].radius, 0.25f);
    EXPECT_FALSE(round.pointLights[0].softFalloff);
    EXPECT_EQ(round.spotLights[0].radius, 0.1f);
    EXPECT_TRUE(round.spotLights[0].softFalloff);
    EXPECT_NE(plain.contentHash(), round.contentHash());
    EXPECT_NE(round.contentHash(), loadScene(scene(R"(, "radius": 0.25)", R"(, "radius": 0.1)")).contentHash());
    EXPECT_EQ(plain.contentHash(), loadScene(scene(R"(, "radius": 0)", "")).contentHash());
    const std::string p = dir.path("s.json");
    EXPECT_EQ(loadError(scene(R"(, "radius": -1)", "")),
              p + ": point_lights[0].radius: must be in [0, 1e11] world units");
    EXPECT_EQ(loadError(scene("", R"(, "soft_falloff": 1)")),
              p + ": spot_lights[0].soft_falloff: expected true or false");
    Scene s = plain;
    s.spotLights[0].radius = std::nanf("");
    try {
        checkSceneLimits(s);
        ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()), p + ": spot light 0: radius nan is not in [0, 1e11] world units");
    }
}

TEST(LightImport, EnvironmentAndSunPhotonsStartOnADiscOutsideTheBoundingSphere) {
    Scene s = test::makeScene({{glm::vec3(0, 0, 0), glm::vec3(2, 0, 0), glm::vec3(0, 2, 1)}});
    s.environment.radiance = glm::vec3(1.f);
    s.directionalLights.push_back({"", glm::normalize(glm::vec3(1, -1, 0)), glm::vec3(2.f)});
    const LightSet lights(s);
    const BoundingSphere b = boundingSphere(s);
    Rng rng(5, 0);
    glm::dvec3 meanSky(0.0);
    int sky = 0;
    for (int i = 0; i < 100000; ++i) {
        const LightSet::Emission e = lights.emit(rng);
        const glm::dvec3 o = glm::dvec3(e.origin) - b.centre, d(e.direction);
        // On the plane tangent to the sphere at -R d, within R of the tangent point.
        EXPECT_NEAR(glm::dot(o, d), -b.radius, 1e-5 * b.radius);
        EXPECT_LE(glm::length(o + b.radius * d), b.radius * (1 + 1e-5));
        if (glm::length(d - glm::dvec3(glm::normalize(glm::vec3(1, -1, 0)))) > 1e-6) {
            meanSky += d;
            ++sky;
        }
    }
    // The sky's share of the power: 4 pi^2 R^2 L against the sun's pi R^2 E: 4 pi / (4 pi + 2).
    EXPECT_NEAR(double(sky) / 100000, 4 * kPi / (4 * kPi + 2), 0.005);
    // Sky directions uniform over the sphere: mean ~0 (1 sigma per axis ~0.002).
    EXPECT_LT(glm::length(meanSky / double(sky)), 0.01);
}

TEST(LightImport, BlenderExportedGlb) {
    // tests/data/blender_lights/lights_camera.glb, written by Blender 4.5's glTF exporter from
    // make_lights_camera.py there. Blender is Z-up, glTF Y-up: Blender (x, y, z) is glTF
    // (x, z, -y). Powers: the point's 100 W and the spot's 200 W (a point light masked by its
    // cone: 200 / 4 pi W/sr on the axis), the sun's 3 W/m^2; the camera's yfov is Blender's
    // vertical angle of its 400x300 frame, 0.73626 rad.
    const std::string p = test::sourceDir() + "/tests/data/blender_lights/lights_camera.glb";
    const Scene s = loadScene(p);
    ASSERT_EQ(s.pointLights.size(), 1u);
    expectNear(s.pointLights[0].position, {1, 3, -2}, 1e-5f, "point");
    expectNear(s.pointLights[0].power, {100, 50, 25}, 1e-3f, "point power W");
    ASSERT_EQ(s.spotLights.size(), 1u);
    const SpotLight& spot = s.spotLights[0];
    expectNear(spot.position, {0, 2, 0}, 1e-5f, "spot");
    // Blender: -Z turned 30 degrees about +X = (0, sin 30, -cos 30).
    expectNear(spot.direction, {0, -float(std::cos(kPi / 6)), -0.5f}, 1e-5f, "spot direction");
    expectNear(spot.intensity, glm::vec3(float(200 / (4 * kPi))), 1e-4f, "spot W/sr");
    EXPECT_NEAR(spot.outerAngle, kPi / 6, 1e-6);              // spot_size 60 degrees / 2
    EXPECT_NEAR(spot.innerAngle, (1 - 0.25) * kPi / 6, 1e-6);  // blend 0.25
    ASSERT_EQ(s.directionalLights.size(), 1u);
    // Blender: -Z turned 45 degrees about +Y = (-sin 45, 0, -cos 45).
    expectNear(s.directionalLights[0].direction, {-float(std::sqrt(0.5)), -float(std::sqrt(0.5)), 0}, 1e-5f, "sun");
    expectNear(s.directionalLights[0].irradiance, glm::vec3(3.f), 1e-5f, "sun W/m^2");
    ASSERT_EQ(s.cameras.size(), 1u);
    const Camera& c = s.cameras[0];
    EXPECT_EQ(c.name, "CamObj");
    expectNear(c.eye, {0, 2, 6}, 1e-5f, "camera eye");
    // Blender: -Z turned 80 degrees about +X = (0, sin 80, -cos 80).
    const float s80 = float(std::sin(80 * kPi / 180)), c80 = float(std::cos(80 * kPi / 180));
    expectNear(glm::normalize(c.target - c.eye), {0, -c80, -s80}, 1e-5f, "camera look");
    expectNear(c.up, {0, s80, -c80}, 1e-5f, "camera up");
    EXPECT_NEAR(c.fovDegrees, 0.7362615859339549 * 180 / kPi, 1e-4);
    EXPECT_EQ(c.fovAxis, FovAxis::Vertical);
    EXPECT_NEAR(c.aspectRatio, 4.0 / 3.0, 1e-6);
}

// glTF allows two nodes of one name; Assimp's validation refused a light or camera on them
// ("aiScene::mLights[0]: there are more than one nodes with L as name"). Lights and cameras are
// read from the JSON (gltf_lights.h), and Assimp is given the file without them: both load, the
// cameras named apart for --camera, the mesh as before; as .gltf and as .glb.
TEST(LightImport, LightAndCameraNodesOfOneNameLoad) {
    test::TempDir dir;
    const std::string nodes = R"(,
      {"name": "L", "translation": [0, 0, 1], "extensions": {"KHR_lights_punctual": {"light": 0}}},
      {"name": "L", "translation": [0, 0, 2], "extensions": {"KHR_lights_punctual": {"light": 1}}},
      {"name": "C", "translation": [0, 0, 5], "camera": 0},
      {"name": "C", "translation": [0, 0, 6], "camera": 0},
      {"name": "Mesh", "translation": [0, 0, 7], "camera": 0})";
    const std::string text = gltf(nodes, ", 1, 2, 3, 4, 5", R"({"type": "point"}, {"type": "point", "intensity": 2})",
                                  R"({"type": "perspective", "perspective": {"yfov": 0.5}})");
    // The .glb: the same JSON, its buffer in the BIN chunk.
    nlohmann::json j = nlohmann::json::parse(text);
    j["buffers"][0].erase("uri");
    std::string js = j.dump();
    while (js.size() % 4) js.push_back(' ');
    const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    std::string glb = "glTF";
    auto u32 = [&](uint32_t v) { glb.append(reinterpret_cast<const char*>(&v), 4); };
    u32(2);
    u32(uint32_t(12 + 8 + js.size() + 8 + sizeof pos));
    u32(uint32_t(js.size()));
    u32(0x4E4F534Au);
    glb += js;
    u32(uint32_t(sizeof pos));
    u32(0x004E4942u);
    glb.append(reinterpret_cast<const char*>(pos), sizeof pos);
    const std::string plain = dir.write("plain.gltf", gltf("", "", R"({"type": "point"})", ""));
    const Scene ref = loadScene(plain);
    for (const std::string& file : {dir.write("dup.gltf", text), dir.write("dup.glb", glb)}) {
        const Scene s = loadScene(file);
        ASSERT_EQ(s.pointLights.size(), 2u) << file;
        EXPECT_EQ(s.pointLights[0].name, "L");
        EXPECT_EQ(s.pointLights[1].name, "L");
        expectNear(s.pointLights[1].position, {0, 0, 2}, 0.f, "second L");
        ASSERT_EQ(s.cameras.size(), 3u) << file;
        EXPECT_EQ(s.cameras[0].name, "C");
        EXPECT_EQ(s.cameras[1].name, "C.2");
        EXPECT_EQ(s.cameras[2].name, "Mesh");  // a camera node named as the mesh node
        expectNear(s.cameras[1].eye, {0, 0, 6}, 0.f, "second C");
        EXPECT_EQ(s.positions, ref.positions) << file;
        EXPECT_EQ(s.triangles, ref.triangles) << file;
    }
}

}  // namespace
}  // namespace vdb_bake
