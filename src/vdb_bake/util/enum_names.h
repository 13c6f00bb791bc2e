// The names of a choice option's values (a render mode, a cache filter, a backend, ...): one
// table per enum, from which its name, its parse with the one error text, and the lists of
// choices the CLI's --help and checks show all come.
//
// Pipeline position: util; each enum's owner defines its table beside the enum.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "vdb_bake/util/error.h"

namespace vdb_bake {

/// One name of a value. A value may have several (the first is its name; the others are
/// accepted aliases, listed after it with '|' unless @p listed is false).
template <typename E>
struct EnumName {
    E value;
    const char* name;
    bool listed = true;
};

/// The name of @p value in @p table ("?" for a value it does not hold).
template <typename E, size_t N>
const char* enumName(const EnumName<E> (&table)[N], E value) {
    for (const EnumName<E>& e : table)
        if (e.value == value) return e.name;
    return "?";
}

/// The value named @p text in @p table, else UsageError "OPTION: unknown NOUN 'text' (use a, b
/// or c)" naming @p option (util/error.h).
template <typename E, size_t N>
E parseEnum(const EnumName<E> (&table)[N], const std::string& text, const char* option,
            const char* noun) {
    for (const EnumName<E>& e : table)
        if (text == e.name) return e.value;
    std::vector<std::string> choices;
    for (size_t i = 0; i < N; ++i) {
        bool first = true;
        for (size_t j = 0; j < i; ++j) first = first && !(table[j].value == table[i].value);
        if (first)
            choices.push_back(table[i].name);
        else if (table[i].listed)
            choices.back() += std::string("|") + table[i].name;
    }
    std::string list;
    for (size_t i = 0; i < choices.size(); ++i)
        list += (i == 0 ? "" : i + 1 == choices.size() ? " or " : ", ") + choices[i];
    throw UsageError(optionName(option) + ": unknown " + noun + " '" + text + "' (use " + list +
                     ")");
}

/// Every name of @p table that is listed, in table order (a CLI choice flag's --help).
template <typename E, size_t N>
std::vector<std::string> enumNames(const EnumName<E> (&table)[N]) {
    std::vector<std::string> out;
    for (const EnumName<E>& e : table)
        if (e.listed) out.push_back(e.name);
    return out;
}

}  // namespace vdb_bake
