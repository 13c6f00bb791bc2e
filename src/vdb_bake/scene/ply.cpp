#include "vdb_bake/scene/ply.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <set>
#include <sstream>

#include <glm/geometric.hpp>

#include "vdb_bake/util/error.h"

namespace vdb_bake {

namespace {

enum class Format { Ascii, BinaryLittle, BinaryBig };

struct Type {
    const char* name;
    uint8_t bytes;
    bool isInteger, isSigned;
};
// PLY's scalar types under both spellings (Bourke's original names and the sized ones).
constexpr Type kTypes[] = {
    {"char", 1, true, true},     {"int8", 1, true, true},     {"uchar", 1, true, false},
    {"uint8", 1, true, false},   {"short", 2, true, true},    {"int16", 2, true, true},
    {"ushort", 2, true, false},  {"uint16", 2, true, false},  {"int", 4, true, true},
    {"int32", 4, true, true},    {"uint", 4, true, false},    {"uint32", 4, true, false},
    {"float", 4, false, true},   {"float32", 4, false, true}, {"double", 8, false, true},
    {"float64", 8, false, true},
};
const Type* findType(const std::string& name) {
    for (const Type& t : kTypes)
        if (name == t.name) return &t;
    return nullptr;
}

struct Property {
    std::string name;
    const Type* type = nullptr;       // the item type of a list
    const Type* countType = nullptr;  // non-null for a list
};
struct Element {
    std::string name;
    uint64_t count = 0;
    std::vector<Property> properties;
};
struct Header {
    Format format = Format::Ascii;
    std::vector<Element> elements;
    size_t bodyOffset = 0;  // first byte after the end_header line
    int bodyLine = 0;       // its line number
};

// The header grammar: "ply", one format line, then element/property/comment/obj_info lines,
// then end_header, all within the first 64 KiB. Element and property lines have their exact
// shape and unique names. (Assimp 5.2 looped forever on a broken end_header and aborted on a
// second 'face' element: the fuzz findings this grammar was first written against.)
Header readHeader(const std::string& path, const std::string& file) {
    constexpr size_t kMaxHeader = 64 * 1024;
    const std::string head = file.substr(0, kMaxHeader);
    auto bad = [&](int line, const std::string& why) {
        throw InputError(path + ": malformed PLY header: line " + std::to_string(line) + ": " +
                         why);
    };
    Header h;
    size_t pos = 0;
    bool haveFormat = false;
    std::set<std::string> elements, properties;  // names so far; properties of the current element
    for (int line = 1;; ++line) {
        const size_t nl = head.find('\n', pos);
        if (nl == std::string::npos)
            throw InputError(path +
                             ": malformed PLY header: no end_header line in the first 64 KiB");
        std::string text = head.substr(pos, nl - pos);
        pos = nl + 1;
        if (!text.empty() && text.back() == '\r') text.pop_back();
        std::istringstream words(text);
        std::string key;
        words >> key;
        const bool freeText = key == "comment" || key == "obj_info";  // may hold UTF-8
        for (unsigned char ch : text)
            if ((ch < 0x20 && ch != '\t') || ch == 0x7f)
                bad(line, "control character");
            else if (ch > 0x7f && !freeText)
                bad(line, "non-ASCII byte");
        if (line == 1) {
            if (text != "ply") bad(1, "the file must start with a 'ply' line");
            continue;
        }
        if (key == "end_header") {
            if (!haveFormat) bad(line, "end_header before the format line");
            h.bodyOffset = pos;
            h.bodyLine = line + 1;
            return h;
        }
        if (key == "format") {
            std::string kind, version;
            words >> kind >> version;
            if (kind == "ascii")
                h.format = Format::Ascii;
            else if (kind == "binary_little_endian")
                h.format = Format::BinaryLittle;
            else if (kind == "binary_big_endian")
                h.format = Format::BinaryBig;
            else
                bad(line, "unknown format '" + kind.substr(0, 40) + "'");
            if (version != "1.0")
                bad(line, "unsupported PLY version '" + version.substr(0, 40) + "'");
            haveFormat = true;
        } else if (key == "element") {
            std::string name, count, extra;
            words >> name >> count >> extra;
            if (name.empty() || count.empty() || !extra.empty() ||
                count.find_first_not_of("0123456789") != std::string::npos || count.size() > 12)
                bad(line, "expected 'element NAME COUNT'");
            if (!elements.insert(name).second)
                bad(line, "element '" + name.substr(0, 40) + "' appears twice");
            h.elements.push_back({name, std::stoull(count), {}});
            properties.clear();
        } else if (key == "property") {
            std::string type, name, extra;
            words >> type;
            if (elements.empty()) bad(line, "property before any element");
            Property p;
            if (type == "list") {
                std::string countType, itemType;
                words >> countType >> itemType >> name >> extra;
                p.countType = findType(countType);
                p.type = findType(itemType);
                if (!p.countType || !p.type || name.empty() || !extra.empty())
                    bad(line, "expected 'property list COUNT_TYPE ITEM_TYPE NAME'");
                if (!p.countType->isInteger) bad(line, "a list count must have an integer type");
            } else {
                words >> name >> extra;
                p.type = findType(type);
                if (!p.type || name.empty() || !extra.empty())
                    bad(line, "expected 'property TYPE NAME'");
            }
            if (!properties.insert(name).second)
                bad(line, "property '" + name.substr(0, 40) + "' appears twice");
            p.name = name;
            h.elements.back().properties.push_back(p);
        } else if (key != "comment" && key != "obj_info") {
            bad(line, "unknown keyword '" + key.substr(0, 40) + "'");
        }
    }
}

// ASCII data holds numbers only (nan and inf included; non-finite coordinates are refused
// later, by vertex), one line per element instance, as every exporter writes them. Checked over
// the whole body first so that the message names the first bad line whatever element it is in.
void checkAsciiBody(const std::string& path, const std::string& file, const Header& h) {
    static const std::string kAllowed = "0123456789+-.eEnNaAiIfF \t\r\n";
    bool ok[256] = {};
    for (unsigned char ch : kAllowed) ok[ch] = true;
    int line = h.bodyLine;
    uint64_t dataLines = 0, expected = 0;  // lines holding a number; instances announced
    for (const Element& e : h.elements) expected += e.count;
    bool content = false;
    for (size_t i = h.bodyOffset; i < file.size(); ++i) {
        const unsigned char ch = static_cast<unsigned char>(file[i]);
        if (ch == '\n') {
            ++line;
            dataLines += content;
            content = false;
        } else if (ch != ' ' && ch != '\t' && ch != '\r') {
            content = true;
        }
        if (!ok[ch]) {
            char hex[8];
            std::snprintf(hex, sizeof hex, "0x%02x", unsigned(ch));
            throw InputError(path + ": malformed PLY data: line " + std::to_string(line) +
                             ": byte " + hex + " in an ASCII PLY file (numbers only)");
        }
    }
    dataLines += content;
    if (dataLines != expected)
        throw InputError(path + ": malformed PLY data: the header announces " +
                         std::to_string(expected) + " element lines, the file has " +
                         std::to_string(dataLines));
}

/// Reads values one at a time from the body, ASCII or binary, with every read bounded.
class Body {
public:
    Body(const std::string& path, const std::string& file, const Header& h)
        : mPath(path), mFile(file), mFormat(h.format), mPos(h.bodyOffset), mLine(h.bodyLine - 1) {}

    [[noreturn]] void fail(const std::string& why) const {
        throw InputError(mPath + ": malformed PLY data: " +
                         (mFormat == Format::Ascii ? "line " + std::to_string(mLine) + ": " : "") +
                         why);
    }

    /// Starts the next element instance (ASCII: the next non-blank line).
    void beginInstance() {
        if (mFormat != Format::Ascii) return;
        for (;;) {
            if (mPos >= mFile.size()) fail("the file ends before the last element");
            const size_t nl = mFile.find('\n', mPos);
            const size_t end = nl == std::string::npos ? mFile.size() : nl;
            ++mLine;
            mLineText.assign(mFile, mPos, end - mPos);
            mPos = end + (nl == std::string::npos ? 0 : 1);
            mTokenAt = 0;
            if (mLineText.find_first_not_of(" \t\r") != std::string::npos) return;
        }
    }
    /// Ends an instance: an ASCII line must hold nothing more.
    void endInstance(const Element& e) {
        if (mFormat == Format::Ascii &&
            mLineText.find_first_not_of(" \t\r", mTokenAt) != std::string::npos)
            fail("more values than element '" + e.name + "' has properties");
    }

    double value(const Type& t, const char* what) {
        if (mFormat == Format::Ascii) return asciiValue(t, what);
        if (t.bytes > mFile.size() - mPos)
            fail("the file ends inside element data (" + std::string(what) + ")");
        unsigned char b[8];
        std::memcpy(b, mFile.data() + mPos, t.bytes);
        mPos += t.bytes;
        if (mFormat == Format::BinaryBig)
            for (int i = 0; i < t.bytes / 2; ++i) std::swap(b[i], b[t.bytes - 1 - i]);
        auto get = [&](auto v) {
            std::memcpy(&v, b, sizeof v);
            return double(v);
        };
        if (!t.isInteger) return t.bytes == 4 ? get(float()) : get(double());
        switch (t.bytes) {
            case 1:
                return t.isSigned ? get(int8_t()) : get(uint8_t());
            case 2:
                return t.isSigned ? get(int16_t()) : get(uint16_t());
            default:
                return t.isSigned ? get(int32_t()) : get(uint32_t());
        }
    }
    /// Bytes left, for bounding counts before allocating (ASCII: a value takes at least 2).
    uint64_t bytesLeft() const { return mFile.size() - mPos; }
    bool binary() const { return mFormat != Format::Ascii; }
    /// After the last element: binary data may be followed by line ends only.
    void end() const {
        if (binary() && mFile.find_first_not_of("\r\n", mPos) != std::string::npos)
            throw InputError(mPath +
                             ": malformed PLY data: " + std::to_string(mFile.size() - mPos) +
                             " bytes after the last element the header announces");
    }

private:
    double asciiValue(const Type& t, const char* what) {
        const size_t start = mLineText.find_first_not_of(" \t\r", mTokenAt);
        if (start == std::string::npos)
            fail("fewer values than the header announces (" + std::string(what) + ")");
        size_t stop = mLineText.find_first_of(" \t\r", start);
        if (stop == std::string::npos) stop = mLineText.size();
        const std::string token = mLineText.substr(start, stop - start);
        mTokenAt = stop;
        char* endp = nullptr;
        const double v = std::strtod(token.c_str(), &endp);
        if (endp != token.c_str() + token.size())
            fail("'" + token.substr(0, 40) + "' is not a number");
        if (t.isInteger && !(std::floor(v) == v))
            fail("'" + token.substr(0, 40) + "' is not an integer (" + std::string(what) +
                 " has type " + t.name + ")");
        return v;
    }

    const std::string& mPath;
    const std::string& mFile;
    Format mFormat;
    size_t mPos;
    int mLine;
    std::string mLineText;
    size_t mTokenAt = 0;
};

/// Splits a polygon into triangles (see ply.h).
void triangulate(const std::vector<uint32_t>& poly, const std::vector<glm::dvec3>& p,
                 PlyMesh& out) {
    const size_t n = poly.size();
    if (n < 3) {
        ++out.skippedFaces;
        return;
    }
    size_t first = 0;
    if (n == 4) {
        const glm::dvec3 a = p[poly[0]], b = p[poly[1]], c = p[poly[2]], d = p[poly[3]];
        if (glm::dot(glm::cross(b - a, c - a), glm::cross(c - a, d - a)) < 0.0)
            first = 1;  // diagonal b-d
    }
    for (size_t i = 1; i + 1 < n; ++i)
        out.triangles.push_back({poly[first], poly[(first + i) % n], poly[(first + i + 1) % n]});
}

}  // namespace

PlyMesh readPly(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path + ": cannot open for reading");
    const std::string file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const Header h = readHeader(path, file);

    // What to take: vertex x, y, z and the face index lists.
    const Element* vertex = nullptr;
    int xyz[3] = {-1, -1, -1};
    const Element* face = nullptr;
    int indices = -1;
    for (const Element& e : h.elements) {
        if (e.name == "vertex") {
            vertex = &e;
            for (size_t i = 0; i < e.properties.size(); ++i)
                for (int k = 0; k < 3; ++k)
                    if (e.properties[i].name == std::string(1, char('x' + k))) xyz[k] = int(i);
        } else if (e.name == "face") {
            face = &e;
            for (size_t i = 0; i < e.properties.size(); ++i)
                if (e.properties[i].name == "vertex_indices" ||
                    e.properties[i].name == "vertex_index")
                    indices = int(i);
        }
    }
    auto bad = [&](const std::string& why) {
        throw InputError(path + ": malformed PLY header: " + why);
    };
    if (!vertex) bad("no 'vertex' element");
    for (int k = 0; k < 3; ++k)
        if (xyz[k] < 0 || vertex->properties[size_t(xyz[k])].countType)
            bad(std::string("element 'vertex' has no scalar property '") + char('x' + k) + "'");
    if (face && face->count > 0) {
        if (indices < 0) bad("element 'face' has no list property 'vertex_indices'");
        const Property& p = face->properties[size_t(indices)];
        if (!p.countType) bad("property '" + p.name + "' of element 'face' must be a list");
        if (!p.type->isInteger)
            bad("property '" + p.name + "' of element 'face' must have integer items");
    }
    if (vertex->count > std::numeric_limits<uint32_t>::max())
        bad("element 'vertex' announces " + std::to_string(vertex->count) +
            " vertices; at most 2^32 - 1");
    const uint64_t vertexCount = vertex->count;
    if (h.format == Format::Ascii) checkAsciiBody(path, file, h);

    PlyMesh mesh;
    std::vector<uint32_t> polygons, polygonSizes;  // face index lists, flattened
    Body body(path, file, h);
    for (const Element& e : h.elements) {
        // Each instance takes at least this many bytes: refuse an impossible count before
        // reserving.
        uint64_t minBytes = 0;
        for (const Property& p : e.properties)
            minBytes += p.countType ? p.countType->bytes : p.type->bytes;
        if (!body.binary()) minBytes = e.properties.empty() ? 1 : 2 * e.properties.size();
        if (minBytes > 0 && e.count > body.bytesLeft() / minBytes)
            body.fail("element '" + e.name + "' announces " + std::to_string(e.count) +
                      " instances of " + std::to_string(minBytes) + "+ bytes, the file has " +
                      std::to_string(body.bytesLeft()) + " left");
        if (&e == vertex) mesh.positions.reserve(size_t(e.count));
        std::vector<uint32_t> poly;
        for (uint64_t n = 0; n < e.count; ++n) {
            body.beginInstance();
            glm::dvec3 pos(0.0);
            for (size_t pi = 0; pi < e.properties.size(); ++pi) {
                const Property& p = e.properties[pi];
                if (!p.countType) {
                    const double v = body.value(*p.type, p.name.c_str());
                    if (&e == vertex)
                        for (int k = 0; k < 3; ++k)
                            if (int(pi) == xyz[k]) pos[k] = v;
                    continue;
                }
                const double count = body.value(*p.countType, "list count");
                if (count < 0)
                    body.fail("a list of element '" + e.name + "' has the negative count " +
                              std::to_string(int64_t(count)));
                const uint64_t items = uint64_t(count);
                if (body.binary() && items > body.bytesLeft() / p.type->bytes)
                    body.fail("a list of " + std::to_string(items) +
                              " items runs past the end of the file");
                const bool take = &e == face && int(pi) == indices;
                if (take) poly.clear();
                for (uint64_t i = 0; i < items; ++i) {
                    const double v = body.value(*p.type, p.name.c_str());
                    if (!take) continue;
                    if (v < 0 || v >= double(vertexCount))
                        throw InputError(
                            path + ": face " + std::to_string(n + 1) + " references vertex " +
                            (v < 0 ? std::to_string(int64_t(v)) : std::to_string(uint64_t(v) + 1)) +
                            " of " + std::to_string(vertexCount));
                    poly.push_back(uint32_t(v));
                }
                if (take) {
                    polygons.insert(polygons.end(), poly.begin(), poly.end());
                    polygonSizes.push_back(uint32_t(poly.size()));
                }
            }
            body.endInstance(e);
            if (&e == vertex) mesh.positions.push_back(pos);
        }
    }
    body.end();

    std::vector<uint32_t> poly;
    size_t at = 0;
    for (uint32_t size : polygonSizes) {
        poly.assign(polygons.begin() + long(at), polygons.begin() + long(at + size));
        at += size;
        triangulate(poly, mesh.positions, mesh);
    }
    return mesh;
}

}  // namespace vdb_bake
