// Numbers typed by a user (flag values, "x=0.5" slice positions, "x,y,z" vectors), read one way
// everywhere: decimal only (no hex "0x10", no octal "010" = 8, no blanks, no trailing text),
// an optional sign, an optional exponent. strtod alone takes hex, "nan", leading blanks.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace vdb_bake {

/// The value of @p text when it is a finite decimal number ("-1.5e3", "+2", "010" = 10);
/// nullopt for anything else, including "nan", "inf" and values beyond double.
std::optional<double> parseDecimal(const std::string& text);

/// The value of @p text when it is a whole decimal number within long long; else nullopt.
std::optional<long long> parseDecimalInteger(const std::string& text);

/// Exactly @p count comma-separated decimal numbers ("1,2.5,-3"): no empty element, no
/// trailing comma, no blanks. Throws UsageError "@p flag: expected @p shape (COUNT decimal
/// numbers), got 'TEXT'" otherwise.
std::vector<double> parseDecimalList(const std::string& text, size_t count, const std::string& flag,
                                     const std::string& shape);

}  // namespace vdb_bake
