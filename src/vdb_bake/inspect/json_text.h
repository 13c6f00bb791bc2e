// JSON output of `inspect --json` and `inspect --slice --json`: text from a VDB file (grid
// names, metadata) is whatever bytes another tool wrote, and JSON must be UTF-8. A string that
// is not valid UTF-8 is read as Latin-1 (each byte one code point: lossless, and what a
// Houdini or Blender file of an older pipeline most likely holds), so nlohmann's dump never
// throws type_error.316 and no byte is dropped.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace vdb_bake {

/// True when @p s is well-formed UTF-8 (no overlong forms, surrogates or code points > U+10FFFF).
bool isUtf8(const std::string& s);
/// @p s as UTF-8: unchanged when it is UTF-8 already, else each byte as the Latin-1 code point.
std::string asUtf8(const std::string& s);
/// A copy of @p j with every string and key made UTF-8 (asUtf8); for nlohmann::json and
/// nlohmann::ordered_json (the stats files keep their keys' order).
template <class Json>
Json utf8Copy(const Json& j) {
    if (j.is_string()) return Json(asUtf8(j.template get<std::string>()));
    if (j.is_array()) {
        Json a = Json::array();
        for (const auto& e : j) a.push_back(utf8Copy(e));
        return a;
    }
    if (j.is_object()) {
        Json o = Json::object();
        for (auto it = j.begin(); it != j.end(); ++it) o[asUtf8(it.key())] = utf8Copy(it.value());
        return o;
    }
    return j;
}
/// @p j dumped with 2-space indent and a final newline, every string and key made UTF-8.
std::string dumpJsonText(const nlohmann::json& j);
std::string dumpJsonText(const nlohmann::ordered_json& j);

}  // namespace vdb_bake
