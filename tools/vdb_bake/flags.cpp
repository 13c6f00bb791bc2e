#include "flags.h"

#include "vdb_bake/scene/scene.h"
#include "vdb_bake/util/decimal.h"

#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <regex>

#include "vdb_bake/cache/backend.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake::cli {

// The command line as typed (shell-quoted where needed), recorded in every file's metadata.
std::string quoteArg(const std::string& a) {
    if (!a.empty() && a.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                          "0123456789-_=+,./:@%") == std::string::npos)
        return a;
    std::string q = "'";
    for (char c : a) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
}

namespace {
std::string gInMemoryBakeFlags = "--photons";
}

std::string flagSpelling(const std::string& name) {
    if (name == "output") return "-o";
    if (name == "bake") return gInMemoryBakeFlags;
    std::string flag = "--" + name;
    for (char& c : flag)
        if (c == '_') c = '-';
    return flag;
}

void setInMemoryBakeFlags(const std::string& flags) { gInMemoryBakeFlags = flags; }

std::string cliMessage(const std::exception& e) {
    if (const auto* error = dynamic_cast<const Error*>(&e)) return error->text(flagSpelling);
    return e.what();
}

std::string withoutFlag(const std::exception& e) {
    const std::string message = cliMessage(e);
    const size_t colon = message.find(": ");
    return message.rfind("-", 0) == 0 && colon != std::string::npos ? message.substr(colon + 2)
                                                                    : message;
}

// A choice flag: --help lists @p names, a value is checked by @p parse.
CLI::Validator choice(const std::vector<std::string>& names,
                      const std::function<void(const std::string&)>& parse) {
    std::string desc;
    for (const auto& n : names) desc += (desc.empty() ? "{" : ",") + n;
    return CLI::Validator(
        [parse](std::string& s) -> std::string {
            try {
                parse(s);
                return {};
            } catch (const UsageError& e) {
                return withoutFlag(e);
            }
        },
        desc + "}");
}

// A flag whose value, when given, must be > 0 (its field uses 0 for "automatic").
CLI::Validator positive() {
    return CLI::Validator(
        [](std::string& s) -> std::string {
            double v = 0.0;
            if (!CLI::detail::lexical_cast(s, v) || !(v > 0.0)) return "must be > 0";
            return std::isfinite(v) ? "" : "must be a positive finite number";
        },
        "> 0");
}

CLI::Validator relativeError() {
    return CLI::Validator(
        [](std::string& s) -> std::string {
            double v = 0.0;
            return CLI::detail::lexical_cast(s, v) && v > 0.0 && v <= 1.0
                       ? ""
                       : withoutFlag(UsageError(kTargetErrorRange));
        },
        "(0, 1]");
}

// A flag whose value, when given, must be in [lo, hi] (its field uses 0 for "automatic").
CLI::Validator intRange(int lo, int hi) {
    const std::string msg = "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
    return CLI::Validator(
        [lo, hi, msg](std::string& s) -> std::string {
            int v = 0;
            return CLI::detail::lexical_cast(s, v) && v >= lo && v <= hi ? "" : msg;
        },
        "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
}

// An unsigned flag: CLI11 would wrap "-1" around to 2^64 - 1.
CLI::Validator notNegative() {
    return CLI::Validator(
        [](std::string& s) -> std::string {
            return s.find('-') == std::string::npos ? "" : "must be a whole number >= 0";
        },
        ">= 0");
}

// Every value flag of every subcommand: numbers are decimal (CLI11 reads 010 as octal and 0x10
// as hex, and clamps an unsigned overflow), and no flag takes an empty value as "unset".
void makeValuesStrict(CLI::App& app) {
    static const std::regex kInt("[+-]?[0-9]+");
    static const std::regex kFloat("[+-]?([0-9]+[.]?[0-9]*|[.][0-9]+)([eE][+-]?[0-9]+)?|[+-]?(inf|infinity|nan)",
                                   std::regex::icase);
    for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; }))
        for (CLI::Option* opt : sub->get_options()) {
            if (opt->get_type_size() == 0) continue;  // a switch such as --quiet
            std::string type = opt->get_type_name();
            type = type.substr(0, type.find_first_of(": "));
            opt->transform(CLI::Validator(
                [type](std::string& s) -> std::string {
                    if (s.empty()) return "must not be empty";
                    if (type == "INT" || type == "UINT") {
                        if (!std::regex_match(s, kInt))
                            return "expected a whole decimal number, got '" + s + "'";
                        if (type == "UINT" && s[0] == '-') return "must be a whole number >= 0";
                        const size_t digits = s[0] == '+' || s[0] == '-' ? 1 : 0;
                        while (s.size() > digits + 1 && s[digits] == '0') s.erase(digits, 1);
                        errno = 0;
                        bool out = false;
                        if (type == "UINT") {
                            (void)std::strtoull(s.c_str(), nullptr, 10);
                        } else {  // every INT flag is an int: CLI11 said "Could not convert" past it
                            const long long v = std::strtoll(s.c_str(), nullptr, 10);
                            out = v < INT_MIN || v > INT_MAX;
                        }
                        if (errno == ERANGE || out) return "'" + s + "' is out of range";
                    } else if (type == "FLOAT" && !std::regex_match(s, kFloat)) {
                        return "expected a decimal number, got '" + s + "'";
                    }
                    return {};
                },
                ""));
        }
}


// The range is the camera rules' (scene/camera_rules.h), checked by the render job's validate;
// a coordinate beyond a float's range becomes inf there and is refused as not finite.
glm::vec3 vec3Flag(const std::string& text, const char* flag) {
    const std::vector<double> v = parseDecimalList(text, 3, flag, "x,y,z");
    return glm::vec3(float(v[0]), float(v[1]), float(v[2]));
}



}  // namespace vdb_bake::cli
