// The CLI's flag helpers: each turns a library parse or rule into a CLI11 check, so a bad value
// is refused while the command line is parsed, with the library's message ("--flag: ...").
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <glm/vec3.hpp>

namespace vdb_bake::cli {

/// @p a shell-quoted where needed (the command line recorded in every file's metadata).
std::string quoteArg(const std::string& a);

/// The CLI's spelling of the library's option @p name (util/error.h): "--" + the name with '-'
/// for '_' ("voxel_size" -> "--voxel-size"), "-o" for output; "bake", a render's in-memory bake
/// options, as the bake flags given (setInMemoryBakeFlags).
std::string flagSpelling(const std::string& name);
/// The render's in-memory bake flags given, as flagSpelling("bake") shows them ("--photons").
void setInMemoryBakeFlags(const std::string& flags);

/// @p e's message with options spelled as flags.
std::string cliMessage(const std::exception& e);

/// The message of a library error without its leading option name (CLI11 puts the flag first).
std::string withoutFlag(const std::exception& e);

/// A choice flag: --help lists @p names, a value is checked by @p parse (which throws UsageError).
CLI::Validator choice(const std::vector<std::string>& names,
                      const std::function<void(const std::string&)>& parse);

/// A flag whose value, when given, must be > 0 and finite (its field uses 0 for "automatic").
CLI::Validator positive();

/// A flag whose value, when given, must be in [lo, hi] (its field uses 0 for "automatic").
CLI::Validator intRange(int lo, int hi);

/// An unsigned flag: CLI11 would wrap "-1" around to 2^64 - 1.
CLI::Validator notNegative();
/// --target-error: a relative error in (0, 1] (photons/photon_tracer.h kTargetErrorRange).
CLI::Validator relativeError();

/// Every value flag of every subcommand of @p app: numbers are decimal (CLI11 reads 010 as octal
/// and 0x10 as hex, and clamps an unsigned overflow), and no flag takes an empty value.
void makeValuesStrict(CLI::App& app);


/// --eye/--target/--up: exactly x,y,z, three decimal numbers (util/decimal.h).
glm::vec3 vec3Flag(const std::string& text, const char* flag);


}  // namespace vdb_bake::cli
