// vdb_bake error types.
//
// Library code throws one of these with enough context for a user to fix the problem
// ("cornell.obj: face 17 references vertex 90 of 80"); the CLI catches once, prints a single
// line and exits non-zero: InputError -> 1 (bad file contents, I/O), UsageError -> 2 (bad flags).
#pragma once

#include <stdexcept>
#include <string>

namespace vdb_bake {

/// Base class of every error vdb_bake reports to a user.
class Error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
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
#define VDB_BAKE_CHECK(cond, msg)                                                          \
    do {                                                                                   \
        if (!(cond))                                                                       \
            throw ::vdb_bake::InternalError(std::string("internal check failed: ") + #cond + \
                                            " (" + (msg) + ") at " + __FILE__ + ":" +      \
                                            std::to_string(__LINE__));                     \
    } while (0)
