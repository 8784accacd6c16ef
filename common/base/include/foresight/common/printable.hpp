// Strings from the wire or from files, made safe for a log line, a terminal or a page.
#pragma once

#include <cstddef>
#include <string>

namespace foresight::log {

/// Printable ASCII kept, every other byte (control characters, escape sequences, non-ASCII, and
/// the backslash itself) as \xNN; at most `max_bytes` of the input ("..." after a cut).
std::string printable(const std::string& text, size_t max_bytes = 256);

}  // namespace foresight::log
