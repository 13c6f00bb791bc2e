// Issue #16: a seeded sweep of every numeric flag of every subcommand through the real vdb_bake
// executable. Each flag gets the same probes -- empty, leading zeros, explicit signs, hex, an
// octal-looking value, exponents, NaN/Inf, 32/64-bit overflow, blanks, trailing garbage, a
// fraction for integers -- plus its documented bounds (min, just below, max, just above) and
// random values inside and outside its range (std::mt19937_64, seed printed; set
// VDB_BAKE_SWEEP_SEED=N to replay a run). Vector flags also get wrong component counts and
// NaN/Inf/huge components.
//
// The oracle for every run: the process exits by itself (no signal, no timeout) with 0, 1 or 2;
// on an error stderr is one line starting "vdb_bake: error:", a usage error (2) names the flag,
// no internal check fired, and the run's directory holds no output and no temporary file; on
// success the outputs exist. The scene and caches are valid, so exit 1 may only be the memory
// budget. A value in the documented range must be accepted, and the value used (read back from
// --stats, --verbose or inspect --json) must be the value given (`--resolution 010` is 10);
// a value out of range, hex, empty, NaN/Inf or an overflow must be refused with exit 2. Where
// the rules leave a choice (leading zeros, a plus sign, blanks, "-0", 1e3 for an integer), every
// flag of a subcommand must make the same choice (docs/RELIABILITY.md, "Flag values").
// HelpListsNoNumericFlagOutsideTheTable parses each subcommand's --help, so a new numeric flag
// cannot escape the sweep.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cli_run.h"
#include "test_util.h"
#include "vdb_bake/util/memory_budget.h"

namespace vdb_bake {
namespace {

namespace fs = std::filesystem;
using Num = long double;  // 64-bit mantissa: every int32, uint64 and double value exactly

constexpr double kTimeoutSeconds = 20.0;  // a run takes ~0.2 s of CPU; a timeout is a failure
constexpr uint64_t kDefaultSeed = 1616;
constexpr Num kInf = std::numeric_limits<Num>::infinity();
constexpr Num kInt32Max = 2147483647.0L;
constexpr Num kUInt64Max = 18446744073709551615.0L;

uint64_t sweepSeed() {
    static const uint64_t seed = [] {
        const char* env = std::getenv("VDB_BAKE_SWEEP_SEED");
        return env && *env ? uint64_t(std::strtoull(env, nullptr, 10)) : kDefaultSeed;
    }();
    return seed;
}

// ---- the scene and caches every run uses ----

// A tiny lit scene whose voxel count stays small at any resolution: a strip 1 unit long and
// 1e-5 wide (so the longest axis, x, is exactly 1 and --resolution N gives voxel 1/(N-1)), a
// 2e-3 floor patch and a 1e-3 light patch 1e-3 above it, facing down (1e-3 is well above the
// ray offset, 1e-5 of the scene diagonal). At --resolution 32768 it has ~38k voxels (0.6 s).
// The camera looks down at the patches.
constexpr const char* kMtl =
    "newmtl light\nKd 0.5 0.5 0.5\nKe 5 5 5\nnewmtl floor\nKd 0.5 0.5 0.5\n";
constexpr const char* kObj =
    "mtllib m.mtl\n"
    "v 0 0 0\nv 1 0 0\nv 1 0 0.00001\nv 0 0 0.00001\n"
    "v 0.499 0 0\nv 0.501 0 0\nv 0.501 0 0.002\nv 0.499 0 0.002\n"
    "v 0.4995 0.001 0.0005\nv 0.5005 0.001 0.0005\nv 0.5005 0.001 0.0015\nv 0.4995 0.001 0.0015\n"
    "usemtl floor\nf 1 4 3\nf 1 3 2\nf 5 8 7\nf 5 7 6\n"
    "usemtl light\nf 9 10 11\nf 9 11 12\n";
constexpr const char* kJson =
    "{\"meshes\": [{\"file\": \"s.obj\"}], \"cameras\": [{\"name\": \"main\", "
    "\"eye\": [0.5, 0.003, 0.001], \"target\": [0.5, 0, 0.001], \"up\": [0, 0, 1], \"fov\": "
    "60}]}\n";

struct Fixture {
    std::string dir, scene;
    std::string cache16;  ///< lit bake at --resolution 16: render --cache, inspect --slice/--range
    std::string cache2;   ///< at 2: a 1x1-voxel slice for --pixels-per-voxel up to 1024
    std::string cache2048;  ///< at 2048: a 2048x4-voxel slice for inspect --width up to 16384
    /// Two photon shards (bake --shard-index I/2) at 2048: merge, with --mip-levels up to 10.
    std::string shard0, shard1;
};

// The scene files (written at once) and the caches (baked on first need, ~1 s).
const Fixture& fixture(bool withCaches = false) {
    static test::TempDir dir;
    static Fixture fx = [] {
        Fixture f;
        f.dir = dir.path("");
        dir.write("m.mtl", kMtl);
        dir.write("s.obj", kObj);
        f.scene = dir.write("s.json", kJson);
        f.cache16 = dir.path("c16.vdb");
        f.cache2 = dir.path("c2.vdb");
        f.cache2048 = dir.path("c2048.vdb");
        f.shard0 = dir.path("s0.vdbshard");
        f.shard1 = dir.path("s1.vdbshard");
        return f;
    }();
    static bool baked = false;
    if (withCaches && !baked) {
        baked = true;
        const std::vector<std::pair<std::string, std::string>> caches = {
            {fx.cache16, "16"}, {fx.cache2, "2"}, {fx.cache2048, "2048"}};
        for (const auto& [path, res] : caches) {
            const test::CmdResult r = test::runArgs(
                {"bake", fx.scene, "-o", path, "--resolution", res, "--photons", "1e3", "--quiet"},
                fx.dir, kTimeoutSeconds);
            EXPECT_EQ(r.code, 0) << "baking the sweep's cache " << path << ": " << r.err;
        }
        for (const auto& [path, index] :
             {std::pair{fx.shard0, "0/2"}, std::pair{fx.shard1, "1/2"}}) {
            const test::CmdResult r =
                test::runArgs({"bake", fx.scene, "--resolution", "2048", "--photons", "1e3",
                               "--shard-index", index, "--shard", path, "--quiet"},
                              fx.dir, kTimeoutSeconds);
            EXPECT_EQ(r.code, 0) << "baking the sweep's shard " << path << ": " << r.err;
        }
    }
    return fx;
}

// ---- flags, probes and what each probe must do ----

enum class Kind {
    Int,    ///< CLI11 INT (int32)
    UInt,   ///< CLI11 UINT (uint64: --seed)
    Float,  ///< CLI11 FLOAT (or a component of a FLOAT vector, a --slice world position)
    Count,  ///< a FLOAT that must be whole (--photons, --dump-limit: 1e7 notation)
    Size    ///< --memory-limit: digits, one dot, a K/M/G/T unit
};

struct Range {
    Num lo = -kInf, hi = kInf;
    bool loOpen = false, hiOpen = false;
    bool contains(Num v) const {
        return (loOpen ? v > lo : v >= lo) && (hiOpen ? v < hi : v <= hi);
    }
};

/// One value given to a flag.
struct Probe {
    std::string what;    ///< category: "empty", "bound: max", "random in range", ...
    std::string text;    ///< the number as typed; the flag's template puts it into the value
    bool whole = false;  ///< text is the whole flag value (vector extras), no template
    bool isNumber = false;
    Num value = 0;        ///< what text means, when isNumber
    bool either = false;  ///< the rules allow both outcomes (a sign on an unsigned zero)
    std::string group;    ///< a consistency group: every flag accepts it or every flag refuses it
};

enum class Want { Accept, Refuse, Either };

/// What a run showed of the values it used.
struct Observed {
    nlohmann::json stats, out;  ///< --stats file; inspect --json stdout
    std::string verbose;        ///< stderr of the --verbose rerun
};
using Reader = std::function<std::optional<Num>(const Observed&)>;

struct Arg {
    std::string flag, value;  ///< flag "": value is a token of its own (positional, a switch)
};
using Args = std::vector<Arg>;

struct FlagSpec {
    std::string test;  ///< which TEST() sweeps it
    std::string sub, flag, note;
    Kind kind = Kind::Int;
    Range accept;              ///< documented range: must be accepted
    std::optional<Range> may;  ///< wider: accepted or refused (undocumented); default = accept
    std::string tmpl = "{}";   ///< the flag value around the number: "{},0.003,0.001", "x=@{}"
    std::string base;          ///< the command it is swept in (baseArgs)
    Args set;                  ///< flags added to / replaced in the base command
    std::vector<std::string> drop, outputs;
    Reader read;
    bool verbose = false;  ///< read needs a --verbose rerun
    Num relTol = 0, absTol = 0;
    bool zeroIsAuto = false;  ///< 0 means "all cores": any count >= 1 is the value used
    Num costCap = kInf;       ///< accepted values above it run dry (--memory-limit 1M)
    std::string n = "5", l = "10", f = "7.5";  ///< in-range numbers for the syntax probes
    std::vector<Probe> bounds, extras;
    bool inapplicable = false;  ///< the flag cannot apply here: every value must be refused
    std::string label() const { return sub + " " + flag + (note.empty() ? "" : " (" + note + ")"); }
    const Range& mayRange() const { return may ? *may : accept; }
};

Num parseNum(const std::string& s) {
    return std::strtold(s.c_str(), nullptr);
}

Probe number(const std::string& what, const std::string& text, Num v,
             const std::string& group = "") {
    Probe p;
    p.what = what;
    p.text = text;
    p.isNumber = true;
    p.value = v;
    p.group = group;
    return p;
}
Probe refused(const std::string& what, const std::string& text) {
    Probe p;
    p.what = what;
    p.text = text;
    return p;
}
Probe wholeValue(Probe p) {
    p.whole = true;
    return p;
}

Want wantFor(const FlagSpec& s, const Probe& p) {
    if (!p.isNumber || s.inapplicable) return Want::Refuse;
    if (p.either) return Want::Either;
    const Num v = p.value;
    const bool integral = s.kind == Kind::Int || s.kind == Kind::UInt || s.kind == Kind::Count;
    if (integral && v != std::floor(v)) return Want::Refuse;
    if (s.kind == Kind::Int && (v < -kInt32Max - 1 || v > kInt32Max)) return Want::Refuse;
    if (s.kind == Kind::UInt && (v < 0 || v > kUInt64Max)) return Want::Refuse;
    if (s.accept.contains(v)) return p.group.empty() ? Want::Accept : Want::Either;
    if (s.mayRange().contains(v)) return Want::Either;
    return Want::Refuse;
}

std::string formatNum(Num v, Kind kind) {
    char buf[64];
    if (kind == Kind::Float)
        std::snprintf(buf, sizeof buf, "%.9Lg", v);
    else
        std::snprintf(buf, sizeof buf, "%.0Lf", v);
    return buf;
}

// Seeded random values: two inside the documented range, two outside the range where values
// may go either way.
std::vector<Probe> randomProbes(const FlagSpec& s, std::mt19937_64& rng) {
    std::vector<Probe> out;
    auto uniform = [&](Num a, Num b) {
        return a + (b - a) * Num(std::uniform_real_distribution<double>(0.0, 1.0)(rng));
    };
    auto logUniform = [&](Num a, Num b) { return std::exp(uniform(std::log(a), std::log(b))); };
    auto typed = [&](const std::string& what, Num v) {
        if (s.kind != Kind::Float) v = std::floor(v);
        const std::string text = formatNum(v, s.kind);
        out.push_back(number(what, text, parseNum(text)));
    };
    const Range& a = s.accept;
    const Range& m = s.mayRange();
    // Inside: the closed range, or just inside an open bound.
    const Num lo = a.loOpen ? a.lo + (a.hi - a.lo) * 1e-6L : a.lo;
    const Num hi = a.hiOpen ? a.hi - (a.hi - a.lo) * 1e-6L : a.hi;
    if (s.kind == Kind::UInt) {
        for (int k = 0; k < 2; ++k) {
            const uint64_t v = std::uniform_int_distribution<uint64_t>()(rng);
            out.push_back(number("random in range", std::to_string(v), Num(v)));
        }
        std::string above = "1";  // 21 digits: beyond 2^64
        for (int k = 0; k < 20; ++k) above += char('0' + rng() % 10);
        out.push_back(number("random above range", above, parseNum(above)));
        const uint64_t below = 1 + rng() % 1000000;
        out.push_back(number("random below range", "-" + std::to_string(below), -Num(below)));
        return out;
    }
    const bool wide = lo > 0 && hi / lo > 1e3L;
    for (int k = 0; k < 2; ++k) {
        // A count's first value stays cheap (it runs); the second spans the range.
        const Num top = s.kind == Kind::Count && k == 0 ? std::min(hi, Num(1e5)) : hi;
        typed("random in range", wide ? logUniform(lo, top) : uniform(lo, top));
    }
    const bool haveAbove = std::isfinite(m.hi), haveBelow = std::isfinite(m.lo);
    for (int k = 0; k < 2; ++k) {
        const bool above = haveAbove && (!haveBelow || k == 0);
        if (!haveAbove && !haveBelow) break;
        if (above) {
            Num v = m.hi + (std::fabs(m.hi) + 1) * uniform(0.01L, 100.0L);
            if (s.kind != Kind::Float) v = std::max(std::floor(v), std::floor(m.hi) + 1);
            if (s.kind == Kind::Int && m.hi >= kInt32Max)
                v = kInt32Max + 1 + std::floor(uniform(0, 1e12L));
            typed("random above range", v);
        } else {
            Num v = m.lo - (std::fabs(m.lo) + 1) * uniform(0.01L, 100.0L);
            if (s.kind != Kind::Float) v = std::min(std::floor(v), std::ceil(m.lo) - 1);
            typed("random below range", v);
        }
    }
    return out;
}

// --memory-limit: sizes, binary units.
std::vector<Probe> sizeProbes(std::mt19937_64& rng) {
    const Num K = 1024, M = K * K, G = M * K, T = G * K;
    std::vector<Probe> p = {
        refused("empty", ""),
        number("leading zero", "010G", 10 * G, "leading zero"),
        number("leading zeros", "007.5G", 7.5L * G, "leading zero"),
        number("plus sign", "+5G", 5 * G, "plus sign"),
        number("minus one", "-1G", -G),
        number("negative zero", "-0G", 0),
        refused("hex", "0x10"),
        refused("hex with unit", "0x10G"),
        number("octal-looking", "08G", 8 * G, "leading zero"),
        number("exponent (not a size syntax)", "1e3", 1000, "size exponent"),
        refused("exponent overflow", "1e400"),
        refused("negative exponent overflow", "-1e400"),
        refused("nan", "nan"),
        refused("inf", "inf"),
        refused("-inf", "-inf"),
        number("2^64 bytes", "18446744073709551616", 18446744073709551616.0L),
        number("2^63 bytes", "9223372036854775808", 9223372036854775808.0L),
        number("2^31 bytes", "2147483648", 2147483648.0L),
        number("leading blank", " 5G", 5 * G, "whitespace"),
        number("trailing blank", "5G ", 5 * G, "whitespace"),
        refused("trailing letters", "5abc"),
        refused("trailing letters after the unit", "5Gabc"),
        refused("trailing comma", "5G,"),
        number("fraction", "2.5G", 2.5L * G),
        number("unit M", "512M", 512 * M),
        number("unit lower case", "4g", 4 * G),
        number("unit GiB", "1GiB", G),
        number("unit GB", "1GB", G),
        number("unit K", "1K", K),
        number("unit T", "1T", T),
        number("bound: min (1 byte)", "1", 1),
        number("bound: below min", "0", 0),
        number("bound: below min (fraction)", "0.4", 0.4L),
        number("bound: max (2^60)", "1048576T", 1048576 * T),
        number("bound: above max", "1048577T", 1048577 * T),
    };
    const char* units[] = {"", "K", "M", "G", "T"};
    const Num scale[] = {1, K, M, G, T};
    for (int k = 0; k < 2; ++k) {
        const int u = int(rng() % 5);
        const uint64_t most = uint64_t(std::min<Num>(1048576 * T / scale[u], 1e9L));
        const uint64_t count = 1 + rng() % most;
        p.push_back(
            number("random in range", std::to_string(count) + units[u], Num(count) * scale[u]));
    }
    const uint64_t overT = 1048577 + rng() % 1000000000;
    p.push_back(number("random above range", std::to_string(overT) + "T", Num(overT) * T));
    const uint64_t neg = 1 + rng() % 1000;
    p.push_back(number("random below range", "-" + std::to_string(neg) + "M", -Num(neg) * M));
    return p;
}

std::vector<Probe> probesFor(const FlagSpec& s) {
    std::seed_seq seq{uint32_t(sweepSeed()), uint32_t(sweepSeed() >> 32),
                      uint32_t(std::hash<std::string>()(s.label()))};
    std::mt19937_64 rng(seq);
    if (s.inapplicable)
        return {number("in range", s.n, parseNum(s.n)),
                number("leading zero", "0" + s.l, parseNum(s.l)), s.bounds.front(), s.bounds.at(2)};
    if (s.kind == Kind::Size) return sizeProbes(rng);
    const Num n = parseNum(s.n), l = parseNum(s.l), f = parseNum(s.f);
    const bool integer = s.kind == Kind::Int || s.kind == Kind::UInt;
    // "An unsigned value refuses a sign" (docs/RELIABILITY.md): "-0" may go either way there.
    Probe negativeZero =
        number("negative zero", "-0", 0, s.kind == Kind::UInt ? "" : "negative zero");
    negativeZero.either = s.kind == Kind::UInt;
    std::vector<Probe> p = {
        refused("empty", ""),
        number("leading zero", "0" + s.l, l, "leading zero"),
        number("leading zeros", "00" + s.f, f, "leading zero"),
        number("plus sign", "+" + s.n, n, "plus sign"),
        number("minus one", "-1", -1),
        negativeZero,
        refused("hex", "0x10"),
        number("octal-looking", "08", 8, "leading zero"),
        number("exponent", "1e3", 1000, integer ? "integer exponent" : ""),
        refused("exponent overflow", "1e400"),
        refused("negative exponent overflow", "-1e400"),
        refused("nan", "nan"),
        refused("inf", "inf"),
        refused("-inf", "-inf"),
        number("2^64", "18446744073709551616", 18446744073709551616.0L),
        number("2^63", "9223372036854775808", 9223372036854775808.0L),
        number("2^31", "2147483648", 2147483648.0L),
        number("leading blank", " " + s.n, n, "whitespace"),
        number("trailing blank", s.n + " ", n, "whitespace"),
        refused("trailing letters", s.n + "abc"),
        refused("trailing comma", s.n + ","),
        number("fraction", "2.5", 2.5L),
    };
    if (s.kind == Kind::Float) p.push_back(refused("hex float", "0x1p3"));
    p.insert(p.end(), s.bounds.begin(), s.bounds.end());
    p.insert(p.end(), s.extras.begin(), s.extras.end());
    for (const Probe& r : randomProbes(s, rng)) p.push_back(r);
    return p;
}

std::vector<Probe> boundProbes(const std::string& min, const std::string& belowMin,
                               const std::string& max, const std::string& aboveMax) {
    const std::vector<std::pair<std::string, std::string>> bounds = {
        {"bound: min", min},
        {"bound: below min", belowMin},
        {"bound: max", max},
        {"bound: above max", aboveMax}};
    std::vector<Probe> p;
    for (const auto& [what, text] : bounds)
        if (!text.empty()) p.push_back(number(what, text, parseNum(text)));
    return p;
}

// Wrong component counts, NaN/Inf and huge components of a vector flag whose valid value is
// @p b (the swept component is the first).
std::vector<Probe> vectorProbes(const std::vector<std::string>& b, bool hugeIsValid) {
    auto join = [](const std::vector<std::string>& v) {
        std::string s;
        for (const auto& c : v) s += (s.empty() ? "" : ",") + c;
        return s;
    };
    std::vector<std::string> fewer(b.begin(), b.end() - 1), more = b, nan = b, inf = b, ninf = b,
                                                            huge = b, huge32 = b;
    more.push_back(b.back());
    nan[1] = "nan";
    inf.back() = "inf";
    ninf[1] = "-inf";
    huge[0] = "1e300";
    huge32[0] = "3e38";
    std::vector<Probe> p = {
        wholeValue(refused("one component too few", join(fewer))),
        wholeValue(refused("one component too many", join(more))),
        wholeValue(refused("a NaN component", join(nan))),
        wholeValue(refused("an Inf component", join(inf))),
        wholeValue(refused("a -Inf component", join(ninf))),
        wholeValue(refused("a trailing comma", join(b) + ",")),
    };
    if (hugeIsValid) {
        huge[0] = "-1e300";
        huge32[0] = "-3e38";
        p.push_back(wholeValue(number("a huge component", join(huge), -1e300L)));
        p.push_back(wholeValue(number("a huge float32 component", join(huge32), -3e38L)));
    } else {
        p.push_back(wholeValue(refused("a huge component", join(huge))));
        p.push_back(wholeValue(refused("a huge float32 component", join(huge32))));
    }
    return p;
}

// ---- readers of the values a run used ----

std::optional<Num> jsonNum(const nlohmann::json& j) {
    if (j.is_number_unsigned()) return Num(j.get<uint64_t>());
    if (j.is_number_integer()) return Num(j.get<int64_t>());
    if (j.is_number_float()) return Num(j.get<double>());
    return std::nullopt;
}

std::optional<Num> jsonAt(const nlohmann::json& doc, const std::vector<std::string>& path) {
    const nlohmann::json* j = &doc;
    for (const auto& key : path) {
        if (!j->is_object() || !j->contains(key)) return std::nullopt;
        j = &(*j)[key];
    }
    return jsonNum(*j);
}

Reader stat(std::vector<std::string> path) {
    return [path](const Observed& o) { return jsonAt(o.stats, path); };
}
Reader outJson(std::vector<std::string> path) {
    return [path](const Observed& o) { return jsonAt(o.out, path); };
}
Reader outArray(const std::string& key, size_t index) {
    return [key, index](const Observed& o) -> std::optional<Num> {
        if (!o.out.is_object() || !o.out.contains(key) || !o.out[key].is_array() ||
            o.out[key].size() <= index)
            return std::nullopt;
        return jsonNum(o.out[key][index]);
    };
}
/// The first capture of @p pattern in the --verbose lines.
Reader verboseNum(const std::string& pattern) {
    return [re = std::regex(pattern)](const Observed& o) -> std::optional<Num> {
        std::smatch m;
        if (!std::regex_search(o.verbose, m, re)) return std::nullopt;
        return parseNum(m[1].str());
    };
}

// ---- the commands the flags are swept in ----

// Tiny work everywhere: --resolution 16, 1e3 photons, 16x16 images at 1 spp and 1 gather ray.
// "@/" is the run's own directory.
Args baseArgs(const std::string& base, const Fixture& fx) {
    const Args render = {
        {"", "render"},         {"", fx.scene},           {"-o", "@/out.png"},
        {"--width", "16"},      {"--height", "16"},       {"--spp", "1"},
        {"--gather-rays", "1"}, {"--light-samples", "1"}, {"--stats", "@/stats.json"}};
    if (base == "voxelize")
        return {{"", "voxelize"},
                {"", fx.scene},
                {"-o", "@/out.vdb"},
                {"--resolution", "16"},
                {"--stats", "@/stats.json"}};
    if (base == "bake")
        return {{"", "bake"},           {"", fx.scene},       {"-o", "@/out.vdb"},
                {"--resolution", "16"}, {"--photons", "1e3"}, {"--stats", "@/stats.json"}};
    if (base == "merge")
        return {{"", "merge"},
                {"", fx.shard0},
                {"", fx.shard1},
                {"-o", "@/out.vdb"},
                {"--stats", "@/stats.json"}};
    if (base == "export")
        return {{"", "export"},
                {"", fx.cache16},
                {"", fx.scene},
                {"-o", "@/out.glb"},
                {"--stats", "@/stats.json"}};
    if (base == "render-cache") {
        Args a = render;
        a.insert(a.begin() + 2, {"--cache", fx.cache16});
        return a;
    }
    if (base == "render-bake") {
        Args a = render;
        a.push_back({"--resolution", "16"});
        a.push_back({"--photons", "1e3"});
        return a;
    }
    if (base == "render-path") {
        // Gather mode's flags are refused in path mode (render_job.h, RenderOptionsGiven).
        Args a;
        for (const Arg& x : render)
            if (x.flag != "--gather-rays" && x.flag != "--light-samples") a.push_back(x);
        a.push_back({"--mode", "path"});
        return a;
    }
    if (base == "inspect16")
        return {{"", "inspect"},
                {"", fx.cache16},
                {"--slice", "y=@0"},
                {"-o", "@/out.png"},
                {"", "--json"}};
    if (base == "inspect2")
        return {{"", "inspect"},
                {"", fx.cache2},
                {"--slice", "x=@0"},
                {"-o", "@/out.png"},
                {"", "--json"}};
    if (base == "inspect2048")
        return {{"", "inspect"},
                {"", fx.cache2048},
                {"--slice", "y=@0"},
                {"-o", "@/out.png"},
                {"", "--json"}};
    ADD_FAILURE() << "no base command " << base;
    return {};
}

void setArg(Args& a, const std::string& flag, const std::string& value) {
    for (auto& x : a)
        if (x.flag == flag) {
            x.value = value;
            return;
        }
    a.push_back({flag, value});
}
void dropArg(Args& a, const std::string& flag) {
    a.erase(std::remove_if(a.begin(), a.end(), [&](const Arg& x) { return x.flag == flag; }),
            a.end());
}
std::vector<std::string> argv(const Args& a, const std::string& dir) {
    std::vector<std::string> v;
    auto place = [&](std::string s) {
        for (size_t pos; (pos = s.find("@/")) != std::string::npos;) s.replace(pos, 2, dir + "/");
        return s;
    };
    for (const auto& x : a) {
        if (!x.flag.empty()) v.push_back(x.flag);
        v.push_back(place(x.value));  // an empty value too: it is a probe
    }
    return v;
}

std::string shellQuote(const std::string& a) {
    if (!a.empty() && a.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                          "0123456789-_=+,./:@%") == std::string::npos)
        return a;
    std::string q = "'";
    for (char c : a) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
}

// ---- one run and its oracle ----

struct Case {
    const FlagSpec* spec = nullptr;
    Probe probe;
    Want want = Want::Accept;
    bool dry = false;   ///< an accepted value would take too long: stopped by --memory-limit 1M
    std::string value;  ///< the flag value given
};

struct CaseResult {
    std::string command;
    test::CmdResult run;
    double seconds = 0;  ///< wall time of the case (both runs when there are two)
    bool accepted = false, refused = false;
    std::vector<std::string> problems;
};

std::vector<std::string> listDir(const std::string& dir) {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
}

std::string oneLine(const std::string& s) {
    std::string t = s.size() > 600 ? s.substr(0, 600) + "..." : s;
    for (auto& c : t)
        if (c == '\n') c = '|';
    return t;
}

bool matches(const FlagSpec& s, Num used, Num given) {
    if (s.zeroIsAuto && given == 0) return used >= 1;
    if (s.kind == Kind::Float) given = Num(double(given));  // the CLI reads a double
    return std::fabs(used - given) <= s.absTol + s.relTol * std::fabs(given);
}

const char* kBudget = "vdb_bake: error: --memory-limit: estimated peak memory ";
// Without a limit, an estimate beyond the machine's physical memory is refused the same way.
const char* kMachineBudget = "vdb_bake: error: estimated peak memory ";

CaseResult runCase(const Case& c, const Args& args, const std::string& dir) {
    const FlagSpec& s = *c.spec;
    CaseResult res;
    const std::vector<std::string> cmd = argv(args, dir);
    std::vector<std::string> verboseCmd = cmd;
    verboseCmd.push_back("--verbose");
    fs::create_directories(dir);
    // A value that must be accepted and is reported by --verbose only runs with --verbose at
    // once; should that run fail, the plain run is the one judged (one stderr line).
    bool verbose = s.verbose && c.want == Want::Accept;
    test::CmdResult r = test::runArgs(verbose ? verboseCmd : cmd, dir, kTimeoutSeconds);
    if (verbose && r.code != 0 && !r.timedOut && !r.signal) {
        fs::remove_all(dir);
        fs::create_directories(dir);
        verbose = false;
        r = test::runArgs(cmd, dir, kTimeoutSeconds);
    }
    res.run = r;
    res.command = "vdb_bake";
    for (const auto& a : verbose ? verboseCmd : cmd) res.command += " " + shellQuote(a);
    auto problem = [&](const std::string& p) { res.problems.push_back(p); };
    const std::vector<std::string> files = listDir(dir);
    std::string fileList;
    for (const auto& f : files) fileList += (fileList.empty() ? "" : ", ") + f;
    if (r.timedOut || r.signal) {
        problem(r.timedOut
                    ? "timed out after " + std::to_string(int(kTimeoutSeconds)) + " s (killed)"
                    : "killed by signal " + std::to_string(r.signal) + " (" + strsignal(r.signal) +
                          ")");
        return res;
    }
    if (r.code < 0 || r.code > 2) problem("exit code " + std::to_string(r.code));
    const bool budget =
        r.code == 1 && (r.err.rfind(kBudget, 0) == 0 ||
                        (r.err.rfind(kMachineBudget, 0) == 0 &&
                         r.err.find("is more than this machine's memory") != std::string::npos));
    if (r.code != 0) {
        if (std::count(r.err.begin(), r.err.end(), '\n') != 1 || r.err.empty() ||
            r.err.back() != '\n')
            problem("stderr is not exactly one line");
        if (r.err.rfind("vdb_bake: error:", 0) != 0)
            problem("stderr does not start with 'vdb_bake: error:'");
        if (r.code == 2 && r.err.find(s.flag) == std::string::npos)
            problem("the usage error does not name " + s.flag);
        if (r.err.find("internal check") != std::string::npos) problem("an internal check failed");
        if (r.code == 1 && !budget)
            problem(
                "exit 1 on valid inputs (only the memory budget may stop this run with exit 1)");
        if (!files.empty()) problem("files left in the run's directory: " + fileList);
    } else {
        std::set<std::string> expected(s.outputs.begin(), s.outputs.end());
        for (const auto& o : s.outputs) {
            std::error_code ec;
            if (!fs::exists(dir + "/" + o) || fs::file_size(dir + "/" + o, ec) == 0)
                problem("exit 0 but no output " + o);
        }
        for (const auto& f : files)
            if (!expected.count(f)) problem("exit 0 left an unexpected file: " + f);
        if (r.err.rfind("vdb_bake: error", 0) == 0 ||
            r.err.find("\nvdb_bake: error") != std::string::npos)
            problem("exit 0 after printing an error");
    }
    res.refused = r.code == 2;
    res.accepted = r.code == 0 || (budget && (c.dry || s.kind == Kind::Size));
    if (c.want == Want::Refuse && res.accepted) problem("accepted a value it must refuse");
    if (c.want == Want::Accept && res.refused) problem("refused a value in the documented range");
    if (c.dry && r.code == 0) problem("ran to the end although --memory-limit 1M must stop it");
    if (!res.accepted || c.want == Want::Refuse || !c.probe.isNumber) return res;

    // The value used must be the value given.
    const Num given = c.probe.value;
    if (s.kind == Kind::Size) {
        const Num kSmall = 64.0L * 1048576, kLarge = 2.0L * 1073741824;
        if (r.code == 0 && given < kSmall) problem("exit 0 under a limit below the process' RSS");
        if (budget && given >= kLarge)
            problem("refused by the memory budget under a limit of " +
                    formatBytes(uint64_t(given)));
        if (budget &&
            r.err.find("exceeds the limit of " + formatBytes(uint64_t(std::llround(given))) +
                       ";") == std::string::npos)
            problem("the budget message does not show the limit given (" +
                    formatBytes(uint64_t(std::llround(given))) + ")");
    }
    if (r.code != 0 || !s.read) return res;
    Observed obs;
    if (fs::exists(dir + "/stats.json")) {
        std::ifstream in(dir + "/stats.json");
        obs.stats = nlohmann::json::parse(in, nullptr, false);
    }
    obs.out = nlohmann::json::parse(r.out, nullptr, false);
    if (verbose) {
        obs.verbose = r.err;
    } else if (s.verbose) {
        fs::remove_all(dir);
        fs::create_directories(dir);
        const test::CmdResult v = test::runArgs(verboseCmd, dir, kTimeoutSeconds);
        if (v.code != 0) {
            problem("the --verbose rerun exited " + std::to_string(v.code) + ": " + oneLine(v.err));
            return res;
        }
        obs.verbose = v.err;
    }
    const std::optional<Num> used = s.read(obs);
    if (!used) {
        problem(
            "accepted, but the run does not report the value it used (the flag may be ignored)");
    } else if (!matches(s, *used, given)) {
        char buf[160];
        std::snprintf(buf, sizeof buf, "the value used is %.17Lg, the value given means %.17Lg",
                      *used, given);
        problem(buf);
    }
    // A bake that reports photon hits must have deposited them (a radius that misses every
    // cluster baked an all-zero cache): bake --stats, or render --verbose's in-memory bake.
    std::optional<Num> hits = jsonAt(obs.stats, {"hits_splatted"});
    std::optional<Num> updates = jsonAt(obs.stats, {"cluster_updates"});
    std::smatch m;
    static const std::regex pass(R"(photon pass: (\d+) hits splatted .*, (\d+) cluster updates)");
    if (!hits && std::regex_search(obs.verbose, m, pass)) {
        hits = parseNum(m[1].str());
        updates = parseNum(m[2].str());
    }
    if (hits && updates && *hits > 0 && *updates == 0)
        problem("the bake's " + formatNum(*hits, Kind::Int) +
                " photon hits reached no cluster (0 cluster updates): an all-zero cache");
    return res;
}

// ---- a sweep: every probe of every flag of one TEST, in parallel ----

struct Tally {
    size_t cases = 0, accepted = 0, refused = 0, failed = 0;
};

void sweep(const std::string& testName, const std::vector<FlagSpec>& table) {
    bool needCaches = false;
    for (const FlagSpec& s : table)
        needCaches |= s.test == testName && (s.base == "render-cache" || s.base == "merge" ||
                                             s.base == "export" || s.base.rfind("inspect", 0) == 0);
    const Fixture& fx = fixture(needCaches);
    std::vector<Case> cases;
    std::vector<Args> commands;
    for (const FlagSpec& s : table) {
        if (s.test != testName) continue;
        for (const Probe& p : probesFor(s)) {
            Case c;
            c.spec = &s;
            c.probe = p;
            c.want = wantFor(s, p);
            if (p.whole) {
                c.value = p.text;
            } else {
                c.value = s.tmpl;
                c.value.replace(c.value.find("{}"), 2, p.text);
            }
            c.dry = c.want != Want::Refuse && p.isNumber && p.value > s.costCap;
            Args a = baseArgs(s.base, fx);
            for (const auto& d : s.drop) dropArg(a, d);
            for (const auto& x : s.set) setArg(a, x.flag, x.value);
            if (c.dry) setArg(a, "--memory-limit", "1M");
            dropArg(a, s.flag);
            a.push_back({s.flag, c.value});
            cases.push_back(c);
            commands.push_back(a);
        }
    }
    ASSERT_FALSE(cases.empty()) << testName;
    test::TempDir root;
    std::vector<CaseResult> results(cases.size());
    std::atomic<size_t> next{0};
    const auto t0 = std::chrono::steady_clock::now();
    auto worker = [&] {
        for (size_t i; (i = next++) < cases.size();) {
            char name[32];
            std::snprintf(name, sizeof name, "c%05zu", i);
            const std::string dir = root.path(name);
            const auto start = std::chrono::steady_clock::now();
            results[i] = runCase(cases[i], commands[i], dir);
            results[i].seconds =
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            fs::remove_all(dir);
        }
    };
    std::vector<std::thread> pool;
    for (unsigned k = 0; k < std::max(2u, std::thread::hardware_concurrency()); ++k)
        pool.emplace_back(worker);
    for (auto& t : pool) t.join();
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    // Failures, case by case, with the command line to replay.
    std::map<std::string, Tally> tally;
    std::vector<std::string> order;
    for (size_t i = 0; i < cases.size(); ++i) {
        const Case& c = cases[i];
        const CaseResult& r = results[i];
        const std::string label = c.spec->label();
        if (!tally.count(label)) order.push_back(label);
        Tally& t = tally[label];
        ++t.cases;
        t.accepted += r.accepted;
        t.refused += r.refused;
        if (r.problems.empty()) continue;
        ++t.failed;
        std::string why;
        for (const auto& p : r.problems) why += "\n    - " + p;
        const char* want = c.want == Want::Accept   ? "accept"
                           : c.want == Want::Refuse ? "refuse"
                                                    : "accept or refuse";
        ADD_FAILURE() << label << ", " << c.probe.what << " '" << c.value << "' (must " << want
                      << "):" << why << "\n  command: " << r.command << "\n  exit "
                      << (r.run.signal ? "signal " + std::to_string(r.run.signal)
                                       : std::to_string(r.run.code))
                      << ", stderr: " << oneLine(r.run.err);
    }

    // Consistency: a group's in-range probes are accepted by every flag or refused by every flag.
    std::map<std::string, std::pair<std::vector<std::string>, std::vector<std::string>>> groups;
    for (size_t i = 0; i < cases.size(); ++i) {
        const Case& c = cases[i];
        if (c.probe.group.empty() || c.want != Want::Either ||
            !c.spec->accept.contains(c.probe.value))
            continue;
        const std::string who = c.spec->label() + " '" + c.value + "'";
        if (results[i].accepted)
            groups[c.probe.group].first.push_back(who);
        else if (results[i].refused)
            groups[c.probe.group].second.push_back(who);
    }
    for (const auto& [group, sides] : groups) {
        if (sides.first.empty() || sides.second.empty()) continue;
        auto list = [](const std::vector<std::string>& v) {
            std::string s;
            for (size_t k = 0; k < v.size() && k < 12; ++k) s += "\n    " + v[k];
            return v.size() > 12 ? s + "\n    ... (" + std::to_string(v.size()) + " in all)" : s;
        };
        ADD_FAILURE() << "inconsistent '" << group << "': " << sides.first.size()
                      << " flag values accept it, " << sides.second.size()
                      << " refuse it.\n  accepted:" << list(sides.first)
                      << "\n  refused:" << list(sides.second);
    }

    size_t failed = 0;
    for (const auto& [label, t] : tally) failed += t.failed;
    std::printf(
        "flag sweep %s: seed %llu (VDB_BAKE_SWEEP_SEED=N replays), %zu cases, %zu failed, %.1f s\n",
        testName.c_str(), (unsigned long long)sweepSeed(), cases.size(), failed, seconds);
    for (const auto& label : order) {
        const Tally& t = tally[label];
        std::printf("  %-44s %3zu cases: %3zu accepted, %3zu refused, %3zu failed\n", label.c_str(),
                    t.cases, t.accepted, t.refused, t.failed);
    }
    std::vector<size_t> slow(cases.size());
    for (size_t i = 0; i < slow.size(); ++i) slow[i] = i;
    std::sort(slow.begin(), slow.end(),
              [&](size_t a, size_t b) { return results[a].seconds > results[b].seconds; });
    std::printf("  slowest cases:");
    for (size_t k = 0; k < slow.size() && k < 3; ++k)
        std::printf(" %s '%s' %.1f s;", cases[slow[k]].spec->label().c_str(),
                    cases[slow[k]].value.c_str(), results[slow[k]].seconds);
    std::printf("\n");
    std::fflush(stdout);
}

// ---- the table: every numeric flag of every subcommand ----

FlagSpec spec(const std::string& test, const std::string& sub, const std::string& flag, Kind kind,
              Range accept, const std::string& base) {
    FlagSpec s;
    s.test = test;
    s.sub = sub;
    s.flag = flag;
    s.kind = kind;
    s.accept = accept;
    s.base = base;
    if (sub == "voxelize" || sub == "bake" || sub == "merge")
        s.outputs = {"out.vdb", "stats.json"};
    else if (sub == "export")
        s.outputs = {"out.glb", "stats.json"};
    else if (sub == "render")
        s.outputs = {"out.png", "stats.json"};
    else
        s.outputs = {"out.png"};
    s.relTol = kind == Kind::Float ? 1e-12L : 0;
    return s;
}

Range closed(Num lo, Num hi) {
    return Range{lo, hi, false, false};
}

// Flags bound by the same helper on several subcommands, with the reader each one reports to.
void addGridAndRunFlags(std::vector<FlagSpec>& t, const std::string& test, const std::string& sub,
                        const std::string& base, bool verboseGrid) {
    // --voxel-size: > 0 and at most 32768 voxels along the 1-unit x axis: floor(1/v) + 1 <=
    // 32768, so v > 1/32768. Above the scene's extent (1) the grid has one voxel: undocumented.
    FlagSpec vs =
        spec(test, sub, "--voxel-size", Kind::Float, Range{1.0L / 32768, 1, true, false}, base);
    vs.may = Range{1.0L / 32768, kInf, true, false};
    vs.drop = {"--resolution"};
    vs.n = "0.5";
    vs.l = "0.25";
    vs.f = "0.125";
    vs.bounds = boundProbes("3.0518e-05", "3.0517578125e-05", "1", "");
    vs.bounds.push_back(number("bound: zero", "0", 0));
    vs.extras = {number("huge", "1e300", 1e300L)};
    vs.read = verboseGrid ? verboseNum(R"(grid: voxel size (\S+) world units \(--voxel-size\))")
                          : stat({"voxel_size"});
    vs.verbose = verboseGrid;
    if (verboseGrid) vs.relTol = 1e-5L;
    t.push_back(vs);

    FlagSpec res = spec(test, sub, "--resolution", Kind::Int, closed(2, 32768), base);
    res.bounds = boundProbes("2", "1", "32768", "32769");
    res.bounds.push_back(number("bound: zero", "0", 0));
    if (sub == "voxelize") {
        res.read = stat({"resolution"});
    } else {
        res.read = verboseNum(R"(grid: .*, resolution (\d+),)");
        res.verbose = true;
    }
    t.push_back(res);

    if (sub == "render") return;  // render's run flags are swept with a cache (renderFlags)
    FlagSpec threads = spec(test, sub, "--threads", Kind::Int, closed(0, 65536), base);
    threads.bounds = boundProbes("0", "-1", "65536", "65537");
    threads.read = stat({"threads"});
    threads.zeroIsAuto = true;
    t.push_back(threads);

    FlagSpec mem = spec(test, sub, "--memory-limit", Kind::Size,
                        closed(1, 1048576.0L * 1099511627776.0L), base);
    mem.read = stat({"memory_limit_bytes"});
    t.push_back(mem);

    // MIP levels: 0 ... floor(log2(resolution - 1)); at --resolution 2048 that is 10, so 010
    // (10 decimal, 8 octal) tells the two readings apart.
    FlagSpec mip = spec(test, sub, "--mip-levels", Kind::Int, closed(0, 10), base);
    mip.set = {{"--resolution", "2048"}};
    mip.bounds = boundProbes("0", "-1", "10", "11");
    mip.read = stat({"mip_levels"});
    t.push_back(mip);
}

void addPhotonFlags(std::vector<FlagSpec>& t, const std::string& test, const std::string& sub,
                    const std::string& base, bool verbose) {
    FlagSpec ph = spec(test, sub, "--photons", Kind::Count, closed(1, 1099511627776.0L), base);
    ph.bounds = boundProbes("1", "0", "1099511627776", "1099511627777");
    ph.costCap = 1e5L;
    ph.read = verbose ? verboseNum(R"(photons: (\d+), max depth)") : stat({"photons_emitted"});
    ph.verbose = verbose;
    t.push_back(ph);

    // --radius: at least half a voxel (below it a hit can miss every voxel around it: refused).
    // Both bases bake the 1-unit Cornell box at --resolution 16, a voxel of 1/15 (voxelize.cpp,
    // chooseGrid: longest / (resolution - 1)). Up to half the scene it is a normal kernel; a
    // larger one is undocumented (a radius larger than the grid is to be refused).
    const Num halfVoxel = Num(0.5 * (1.0 / 15.0));
    FlagSpec rad =
        spec(test, sub, "--radius", Kind::Float, Range{halfVoxel, 0.5L, false, false}, base);
    rad.may = Range{halfVoxel, kInf, false, false};
    rad.n = "0.05";
    rad.l = "0.25";
    rad.f = "0.125";
    rad.bounds = boundProbes("0.03333333333333334", "0.0333333333333333", "0.5", "");
    rad.bounds.push_back(number("smallest positive", "5e-324", 5e-324L));
    rad.bounds.push_back(number("zero", "0", 0.0L));
    rad.bounds.push_back(number("larger than the grid", "1e15", 1e15L));
    rad.extras = {number("huge", "1e300", 1e300L)};
    rad.read = verbose ? verboseNum(R"(radius: (\S+) world units \(--radius\))") : stat({"radius"});
    rad.verbose = verbose;
    if (verbose) rad.relTol = 1e-5L;
    t.push_back(rad);

    FlagSpec depth = spec(test, sub, "--max-depth", Kind::Int, closed(1, kInt32Max), base);
    depth.bounds = boundProbes("1", "0", "2147483647", "2147483648");
    depth.read = verbose ? verboseNum(R"(photons: \d+, max depth (\d+))") : stat({"max_depth"});
    depth.verbose = verbose;
    t.push_back(depth);

    // --target-error: a relative error in (0, 1]; the base bake's photons are one round.
    FlagSpec target =
        spec(test, sub, "--target-error", Kind::Float, Range{0, 1, true, false}, base);
    target.n = "0.05";
    target.l = "0.5";
    target.f = "0.25";
    target.bounds = boundProbes("5e-324", "0", "1", "1.000001");
    target.read =
        verbose ? verboseNum(R"(target error: (\S+) \(rounds)") : stat({"target_error", "target"});
    target.verbose = verbose;
    t.push_back(target);
}

FlagSpec seedFlag(const std::string& test, const std::string& sub, const std::string& base,
                  Reader read, bool verbose) {
    FlagSpec seed = spec(test, sub, "--seed", Kind::UInt, closed(0, kUInt64Max), base);
    seed.bounds = boundProbes("0", "-1", "18446744073709551615", "18446744073709551616");
    seed.read = read;
    seed.verbose = verbose;
    return seed;
}

FlagSpec knnFlag(const std::string& test, const std::string& sub, const std::string& base,
                 Reader read, bool verbose) {
    FlagSpec knn = spec(test, sub, "--knn", Kind::Int, closed(1, 100000), base);
    knn.note = "kdtree-knn backend";
    knn.drop = {"--resolution"};
    knn.set = {{"--cache-backend", "kdtree-knn"}};
    knn.bounds = boundProbes("1", "0", "100000", "100001");
    knn.read = read;
    knn.verbose = verbose;
    return knn;
}

// --knn with the octree backend: it cannot apply, so every value must be refused.
FlagSpec knnOctree(const std::string& test, const std::string& sub, const std::string& base) {
    FlagSpec knn = spec(test, sub, "--knn", Kind::Int, closed(1, 100000), base);
    knn.note = "octree backend";
    knn.inapplicable = true;
    knn.bounds = boundProbes("1", "0", "100000", "100001");
    return knn;
}

std::vector<FlagSpec> sweepTable() {
    std::vector<FlagSpec> t;

    // voxelize
    addGridAndRunFlags(t, "Voxelize", "voxelize", "voxelize", false);

    // bake
    addGridAndRunFlags(t, "BakeGrid", "bake", "bake", false);
    addPhotonFlags(t, "BakePhotons", "bake", "bake", false);
    t.push_back(seedFlag("BakePhotons", "bake", "bake", stat({"seed"}), false));
    t.push_back(knnFlag("BakePhotons", "bake", "bake", stat({"knn"}), false));
    t.push_back(knnOctree("BakePhotons", "bake", "bake"));
    FlagSpec dump =
        spec("BakePhotons", "bake", "--dump-limit", Kind::Count, closed(1, 1e9L), "bake");
    dump.set = {{"--dump-photons", "@/d.vdb"}};
    dump.outputs = {"out.vdb", "stats.json", "d.vdb"};
    dump.bounds = boundProbes("1", "0", "1000000000", "1000000001");
    dump.read = stat({"photon_dump", "limit"});
    t.push_back(dump);

    // merge: the fixture's two shards at --resolution 2048, whose grid takes up to 10 MIP levels
    // (so 010, 10 decimal and 8 octal, tells the two readings apart, as for bake).
    FlagSpec mmip = spec("Merge", "merge", "--mip-levels", Kind::Int, closed(0, 10), "merge");
    mmip.bounds = boundProbes("0", "-1", "10", "11");
    mmip.read = stat({"mip_levels"});
    t.push_back(mmip);
    FlagSpec mthreads = spec("Merge", "merge", "--threads", Kind::Int, closed(0, 65536), "merge");
    mthreads.bounds = boundProbes("0", "-1", "65536", "65537");
    mthreads.read = stat({"threads"});
    mthreads.zeroIsAuto = true;
    t.push_back(mthreads);
    FlagSpec mmem = spec("Merge", "merge", "--memory-limit", Kind::Size,
                         closed(1, 1048576.0L * 1099511627776.0L), "merge");
    mmem.read = stat({"memory_limit_bytes"});
    t.push_back(mmem);

    // export: the lit mesh of the fixture's --resolution 16 cache.
    // A float: the documented range is the normal floats > 0; beyond them (a subnormal, a value
    // that rounds to 0 or to infinity as a float) either answer is allowed.
    FlagSpec tol = spec("Export", "export", "--tolerance", Kind::Float,
                        closed(1.17549435e-38L, 3.40282346e38L), "export");
    tol.may = Range{0, kInf, true, true};
    tol.read = stat({"tolerance"});
    tol.relTol = 1e-7L;  // a float, reported as the shortest text that reads back as it
    tol.f = "0.25";
    t.push_back(tol);
    FlagSpec tris =
        spec("Export", "export", "--max-triangles", Kind::Int, closed(1, 2147483648.0L), "export");
    tris.bounds = boundProbes("1", "0", "2147483648", "2147483649");
    tris.read = stat({"max_triangles"});
    t.push_back(tris);
    FlagSpec ethreads =
        spec("Export", "export", "--threads", Kind::Int, closed(0, 65536), "export");
    ethreads.bounds = boundProbes("0", "-1", "65536", "65537");
    ethreads.read = stat({"threads"});
    ethreads.zeroIsAuto = true;
    t.push_back(ethreads);
    FlagSpec lsize =
        spec("Export", "export", "--lightmap-size", Kind::Int, closed(4, 8192), "export");
    lsize.bounds = boundProbes("4", "3", "8192", "8193");
    lsize.read = stat({"lightmap_size"});
    t.push_back(lsize);
    t.push_back(knnOctree("Export", "export", "export"));

    // render: the camera (with a cache)
    struct Vec {
        const char* flag;
        std::vector<std::string> valid;  // a valid value; the first component is swept
        Args others;
    };
    const std::vector<Vec> vecs = {
        {"--eye", {"0.5", "0.003", "0.001"}, {{"--target", "0.5,0,0.001"}, {"--up", "0,0,1"}}},
        {"--target", {"0.5", "0", "0.001"}, {{"--eye", "0.5,0.003,0.001"}, {"--up", "0,0,1"}}},
        {"--up", {"0", "0", "1"}, {{"--eye", "0.5,0.003,0.001"}, {"--target", "0.5,0,0.001"}}},
    };
    for (const Vec& v : vecs) {
        // Camera coordinates: finite, within 1e11 world units (scene/scene.h kMaxWorldCoordinate).
        FlagSpec s = spec("RenderCamera", "render", v.flag, Kind::Float, closed(-1e11L, 1e11L),
                          "render-cache");
        s.tmpl = "{}";
        for (size_t k = 1; k < v.valid.size(); ++k) s.tmpl += "," + v.valid[k];
        s.set = v.others;
        s.bounds = boundProbes("-1e11", "-1.000001e11", "1e11", "1.000001e11");
        s.extras = vectorProbes(v.valid, false);
        const std::string name = std::string(v.flag).substr(2);
        s.read = verboseNum(R"(camera 'command line': .*)" + name + R"( \(([^,]+),)");
        s.verbose = true;
        s.relTol = 1e-5L;
        s.absTol = 1e-30L;
        t.push_back(s);
    }
    FlagSpec fov = spec("RenderCamera", "render", "--fov", Kind::Float, Range{0, 180, true, true},
                        "render-cache");
    fov.bounds = boundProbes("1e-6", "0", "179.999", "180");
    fov.read = verboseNum(R"(, fov (\S+) degrees)");
    fov.verbose = true;
    fov.relTol = 1e-3L;  // printed with 4 digits
    t.push_back(fov);

    // render: the image and the run (with a cache)
    auto image = [&](const char* flag, Num hi, Reader read, bool verbose, Args set = {}) {
        FlagSpec s = spec("RenderImage", "render", flag, Kind::Int, closed(1, hi), "render-cache");
        s.bounds = boundProbes("1", "0", formatNum(hi, Kind::Int), formatNum(hi + 1, Kind::Int));
        s.read = read;
        s.verbose = verbose;
        s.set = set;
        t.push_back(s);
    };
    image("--width", 65536, stat({"width"}), false);
    image("--height", 65536, stat({"height"}), false);
    image("--spp", 1048576, stat({"spp"}), false, {{"--width", "1"}, {"--height", "1"}});
    image("--gather-rays", 65536, stat({"gather_rays"}), false,
          {{"--width", "1"}, {"--height", "1"}});
    image("--light-samples", 1024, verboseNum(R"((\d+) light samples)"), true);
    // --shade-spp: 0 (automatic) .. --spp, here 64 (its bound is the --spp given).
    FlagSpec shade =
        spec("RenderImage", "render", "--shade-spp", Kind::Int, closed(0, 64), "render-cache");
    shade.bounds = boundProbes("0", "-1", "64", "65");
    shade.set = {{"--spp", "64"}, {"--width", "1"}, {"--height", "1"}};
    shade.read = stat({"shade_spp"});
    shade.zeroIsAuto = true;
    t.push_back(shade);
    FlagSpec pd = spec("RenderImage", "render", "--path-depth", Kind::Int, closed(1, kInt32Max),
                       "render-path");
    pd.bounds = boundProbes("1", "0", "2147483647", "2147483648");
    pd.read = verboseNum(R"(path depth (\d+))");
    pd.verbose = true;
    t.push_back(pd);
    FlagSpec threads =
        spec("RenderImage", "render", "--threads", Kind::Int, closed(0, 65536), "render-cache");
    threads.bounds = boundProbes("0", "-1", "65536", "65537");
    threads.read = stat({"threads"});
    threads.zeroIsAuto = true;
    t.push_back(threads);
    FlagSpec mem = spec("RenderImage", "render", "--memory-limit", Kind::Size,
                        closed(1, 1048576.0L * 1099511627776.0L), "render-cache");
    mem.read = stat({"memory_limit_bytes"});
    t.push_back(mem);
    t.push_back(seedFlag("RenderImage", "render", "render-cache",
                         verboseNum(R"(render: .*, seed (\d+),)"), true));

    // render: the in-memory bake
    addGridAndRunFlags(t, "RenderBake", "render", "render-bake", true);
    addPhotonFlags(t, "RenderBake", "render", "render-bake", true);
    t.push_back(knnFlag("RenderBake", "render", "render-bake",
                        verboseNum(R"(photon map: kdtree-knn, .* k = (\d+))"), true));
    t.push_back(knnOctree("RenderBake", "render", "render-bake"));
    FlagSpec bias =
        spec("RenderBake", "render", "--mip-bias", Kind::Float, closed(-16, 16), "render-bake");
    bias.set = {{"--filter", "mip"}};
    bias.bounds = boundProbes("-16", "-16.001", "16", "16.001");
    bias.read = stat({"mip_bias"});
    bias.relTol = 1e-6L;  // a float in the job
    t.push_back(bias);
    FlagSpec rmip =
        spec("RenderBake", "render", "--mip-levels", Kind::Int, closed(0, 10), "render-bake");
    rmip.set = {{"--filter", "mip"}, {"--resolution", "2048"}};
    rmip.bounds = boundProbes("0", "-1", "10", "11");
    rmip.read = stat({"mip_levels"});
    t.push_back(rmip);

    // inspect --slice and its flags
    FlagSpec idx = spec("Inspect", "inspect", "--slice", Kind::Int, closed(0, 15), "inspect16");
    idx.note = "x=@INDEX";
    idx.tmpl = "x=@{}";
    idx.bounds = boundProbes("0", "-1", "15", "16");
    idx.read = outJson({"index"});
    t.push_back(idx);
    // A world position snaps to the nearest voxel centre (voxel 1/15): inside the centres of the
    // first and last voxel it must be accepted, up to their outer faces it may be.
    FlagSpec world = spec("Inspect", "inspect", "--slice", Kind::Float, closed(0, 1), "inspect16");
    world.note = "x=VALUE";
    world.tmpl = "x={}";
    world.may = closed(-0.5L / 15, 1 + 0.5L / 15);
    world.n = "0.5";
    world.l = "0.25";
    world.f = "0.125";
    world.bounds = boundProbes("0", "-0.04", "1", "1.04");
    world.extras = {refused("hex in range", "0x0.8"), refused("hex float in range", "0x1p-1")};
    world.read = outJson({"world"});
    world.absTol = 0.5L / 15 + 1e-9L;
    t.push_back(world);
    // --range MIN,MAX: finite doubles, MIN < MAX.
    FlagSpec range = spec("Inspect", "inspect", "--range", Kind::Float,
                          Range{-1.7976931348623157e308L, 50, false, true}, "inspect16");
    range.note = "MIN of MIN,50";
    range.tmpl = "{},50";
    range.bounds = boundProbes("-1.7976931348623157e308", "-1.8e308", "49.999", "50");
    range.extras = vectorProbes({"0", "50"}, true);
    range.read = outArray("range", 0);
    t.push_back(range);
    FlagSpec ppv =
        spec("Inspect", "inspect", "--pixels-per-voxel", Kind::Int, closed(1, 1024), "inspect2");
    ppv.bounds = boundProbes("1", "0", "1024", "1025");
    ppv.read = [](const Observed& o) -> std::optional<Num> {
        const auto px = outArray("slice_size", 0)(o), voxels = jsonAt(o.out, {"width_voxels"});
        if (!px || !voxels || *voxels <= 0) return std::nullopt;
        return *px / *voxels;
    };
    t.push_back(ppv);
    FlagSpec iw = spec("Inspect", "inspect", "--width", Kind::Int, closed(1, 16384), "inspect2048");
    iw.bounds = boundProbes("1", "0", "16384", "16385");
    iw.read = outArray("slice_size", 0);
    t.push_back(iw);
    return t;
}

const std::vector<FlagSpec>& table() {
    static const std::vector<FlagSpec> t = sweepTable();
    return t;
}

TEST(FlagSweep, Voxelize) {
    sweep("Voxelize", table());
}
TEST(FlagSweep, BakeGrid) {
    sweep("BakeGrid", table());
}
TEST(FlagSweep, BakePhotons) {
    sweep("BakePhotons", table());
}
TEST(FlagSweep, Merge) {
    sweep("Merge", table());
}
TEST(FlagSweep, RenderCamera) {
    sweep("RenderCamera", table());
}
TEST(FlagSweep, RenderImage) {
    sweep("RenderImage", table());
}
TEST(FlagSweep, RenderBake) {
    sweep("RenderBake", table());
}
TEST(FlagSweep, Export) {
    sweep("Export", table());
}
TEST(FlagSweep, Inspect) {
    sweep("Inspect", table());
}

// ---- no numeric flag outside the table ----

// TEXT flags that take no number (paths, names); any other TEXT flag must be classified here or
// swept. A TEXT flag is numeric when its help documents a number, size or vector.
// --shard-index I/K and --photon-range START:COUNT hold numbers in a compound form the sweep's
// kinds do not draw; their bounds and messages are tested in integration/shard_test.cpp.
const std::set<std::string> kTextFlags = {"--output",       "--stats", "--cache", "--camera",
                                          "--dump-photons", "--grid",  "--shard", "--shard-index",
                                          "--photon-range", "--scene", "--voxels"};
const std::regex kNumericText(R"(\bSIZE\b|VALUE|INDEX|x,y,z|MIN,MAX|\bnumber\b)");

struct HelpFlag {
    std::string name, type, text;
};

std::vector<HelpFlag> helpFlags(const std::string& sub) {
    const test::CmdResult r = test::runArgs({sub, "--help"}, fixture().dir, kTimeoutSeconds);
    EXPECT_EQ(r.code, 0) << sub << " --help: " << r.err;
    std::vector<HelpFlag> flags;
    std::istringstream in(r.out);
    bool options = false;
    static const std::regex optionLine(R"(^  (-\S+)(.*)$)");
    static const std::regex typed(R"(^ ((?:INT|UINT|FLOAT|TEXT)\S*)(.*)$)");
    for (std::string line; std::getline(in, line);) {
        if (line == "Options:") {
            options = true;
            continue;
        }
        if (!options) continue;
        std::smatch m;
        if (std::regex_match(line, m, optionLine)) {
            HelpFlag f;
            std::stringstream names(m[1].str());
            for (std::string n; std::getline(names, n, ',');)
                if (n.rfind("--", 0) == 0) f.name = n;
            const std::string rest = m[2].str();
            std::smatch t;
            if (std::regex_match(rest, t, typed)) f.type = t[1].str();
            f.text = rest;
            flags.push_back(f);
        } else if (!flags.empty() && line.rfind("    ", 0) == 0) {
            flags.back().text += " " + line;  // the description on its own line
        }
    }
    return flags;
}

TEST(FlagSweep, HelpListsNoNumericFlagOutsideTheTable) {
    std::set<std::pair<std::string, std::string>> swept;
    for (const FlagSpec& s : table()) swept.insert({s.sub, s.flag});
    std::set<std::pair<std::string, std::string>> numeric;
    for (const std::string sub : {"voxelize", "bake", "merge", "render", "inspect", "export"}) {
        const std::vector<HelpFlag> flags = helpFlags(sub);
        EXPECT_GT(flags.size(), 5u) << sub << " --help lists too few options";
        for (const HelpFlag& f : flags) {
            if (f.type.empty() || f.name.empty()) continue;  // a switch (--quiet), or -h
            const bool number = f.type.rfind("INT", 0) == 0 || f.type.rfind("UINT", 0) == 0 ||
                                f.type.rfind("FLOAT", 0) == 0;
            const bool choice = f.type.find(":{") != std::string::npos;
            const bool text = f.type.rfind("TEXT", 0) == 0 && !choice;
            if (number || (text && std::regex_search(f.text, kNumericText))) {
                numeric.insert({sub, f.name});
                EXPECT_TRUE(swept.count({sub, f.name}))
                    << sub << " " << f.name << " (" << f.type
                    << ") takes a number but is not in the sweep's table";
            } else if (text) {
                EXPECT_TRUE(kTextFlags.count(f.name))
                    << sub << " " << f.name
                    << " is a TEXT flag the sweep does not know: add it to the table "
                    << "if it takes a number, else to kTextFlags. Help: " << f.text;
            }
        }
    }
    for (const auto& [sub, flag] : swept)
        EXPECT_TRUE(numeric.count({sub, flag}))
            << sub << " " << flag << " is in the table but not a numeric flag of --help";
    EXPECT_GE(numeric.size(), 40u);
}

}  // namespace
}  // namespace vdb_bake
