#include "vdb_bake/util/decimal.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <regex>

#include "vdb_bake/util/error.h"

namespace vdb_bake {

std::optional<double> parseDecimal(const std::string& text) {
    static const std::regex kDecimal("[+-]?([0-9]+[.]?[0-9]*|[.][0-9]+)([eE][+-]?[0-9]+)?");
    if (!std::regex_match(text, kDecimal)) return std::nullopt;
    errno = 0;
    const double v = std::strtod(text.c_str(), nullptr);
    if (errno == ERANGE && std::abs(v) > 1.0) return std::nullopt;  // overflow (underflow is ~0)
    if (!std::isfinite(v)) return std::nullopt;
    return v;
}

std::optional<long long> parseDecimalInteger(const std::string& text) {
    static const std::regex kInteger("[+-]?[0-9]+");
    if (!std::regex_match(text, kInteger)) return std::nullopt;
    errno = 0;
    const long long v = std::strtoll(text.c_str(), nullptr, 10);  // base 10: "010" is ten
    if (errno == ERANGE) return std::nullopt;
    return v;
}

std::vector<double> parseDecimalList(const std::string& text, size_t count, const std::string& flag,
                                     const std::string& shape) {
    std::vector<double> out;
    size_t start = 0;
    bool ok = true;
    while (ok) {
        const size_t comma = text.find(',', start);
        const std::optional<double> v = parseDecimal(text.substr(start, comma - start));
        if (!v)
            ok = false;
        else
            out.push_back(*v);
        if (comma == std::string::npos) break;
        start = comma + 1;
    }
    if (!ok || out.size() != count)
        throw UsageError(flag + ": expected " + shape + " (" + std::to_string(count) +
                         " finite decimal numbers), got '" + text + "'");
    return out;
}

}  // namespace vdb_bake
