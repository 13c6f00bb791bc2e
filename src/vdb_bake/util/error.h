// vdb_bake error types.
//
// Library code throws one of these with enough context for a user to fix the problem
// ("cornell.obj: face 17 references vertex 90 of 80"); the CLI catches once, prints a single
// line and exits non-zero: InputError -> 1 (bad file contents, I/O), UsageError -> 2 (bad flags).
//
// An option is named as the library's option structs and the Python module call it, in
// snake_case ("photons: must be >= 1", "voxel_size excludes resolution"), and marked in the text
// (VDB_OPT, optionName) so that each front end shows its own spelling: what() gives the name as
// it is, the CLI gives its flag (Error::text with a spelling: "--voxel-size").
#pragma once

#include <stdexcept>
#include <string>

/// An option's name marked inside an error text, for string literals:
/// `UsageError(VDB_OPT("photons") ": must be >= 1")`. The marks are control characters that no
/// message holds otherwise.
#define VDB_OPT(name) "\x01" name "\x02"

namespace vdb_bake {

/// @p name marked as an option's name inside an error text (VDB_OPT for names known at run time).
inline std::string optionName(const std::string& name) {
    return "\x01" + name + "\x02";
}

/// @p text with every marked option name replaced by @p spell(name) (a callable taking and
/// returning std::string); unmarked text is copied as it is.
template <typename Spell>
std::string spellOptions(const std::string& text, Spell&& spell) {
    std::string out;
    out.reserve(text.size());
    for (size_t i = 0; i < text.size(); ++i) {
        const size_t end = text[i] == '\x01' ? text.find('\x02', i + 1) : std::string::npos;
        if (end == std::string::npos) {
            if (text[i] != '\x01' && text[i] != '\x02') out += text[i];
            continue;
        }
        out += spell(text.substr(i + 1, end - i - 1));
        i = end;
    }
    return out;
}

/// Base class of every error vdb_bake reports to a user.
class Error : public std::runtime_error {
public:
    /// @p text may name options with VDB_OPT / optionName; what() shows them by their names.
    explicit Error(const std::string& text)
        : std::runtime_error(spellOptions(text, [](const std::string& n) { return n; })),
          mText(text) {}
    explicit Error(const char* text) : Error(std::string(text)) {}
    /// The message with each option named by @p spell (the CLI: its flag).
    template <typename Spell>
    std::string text(Spell&& spell) const {
        return spellOptions(mText, spell);
    }

private:
    std::string mText;
};

/// A file that cannot be read, parsed or written, or whose contents are invalid.
class InputError : public Error {
public:
    using Error::Error;
};

/// A flag or option value that is out of range or inconsistent with the others.
class UsageError : public Error {
public:
    using Error::Error;
};

/// Internal invariant violated: a vdb_bake bug, never the user's input.
class InternalError : public Error {
public:
    using Error::Error;
};

/// A third-party exception message made fit for one error line: control characters and runs of
/// blanks collapse to one space and the text is cut at @p maxChars. OpenVDB quotes strings read
/// from a corrupt file in its messages (a garbage length once made one 500 MB long).
inline std::string conciseMessage(const std::string& what, size_t maxChars = 160) {
    std::string out;
    for (unsigned char c : what) {
        const bool blank = c < 0x20 || c == 0x7f || c == ' ';
        if (blank) {
            if (!out.empty() && out.back() != ' ') out += ' ';
        } else {
            out += char(c);
        }
        if (out.size() > maxChars) {
            out.resize(maxChars);
            return out + "...";
        }
    }
    while (!out.empty() && out.back() == ' ') out.pop_back();
    return out;
}

}  // namespace vdb_bake

/// Cheap invariant check that stays on in release builds.
#define VDB_BAKE_CHECK(cond, msg)                                                            \
    do {                                                                                     \
        if (!(cond))                                                                         \
            throw ::vdb_bake::InternalError(std::string("internal check failed: ") + #cond + \
                                            " (" + (msg) + ") at " + __FILE__ + ":" +        \
                                            std::to_string(__LINE__));                       \
    } while (0)
