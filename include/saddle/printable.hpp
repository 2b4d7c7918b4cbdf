// saddle — how text from outside enters a message.
//
// Every saddle::Error passes its context, problem and hint through printable() (the context cut
// at 512 bytes, the problem and hint at 1024), and the readers quote header values with it, so
// no file name, header value or command-line word can put a raw escape sequence on a terminal.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace saddle {

// Makes text that came from outside — a file name, a header value, a command-line word — safe
// to put in a one-line message: control characters (C0, DEL, C1) and bytes that are not part
// of valid UTF-8 become \xNN; printable text, UTF-8 included, is kept, and so is text already
// escaped this way. Text longer than `max_bytes` is cut there and ends in "...", so a 4 KB
// header line cannot flood a terminal.
std::string printable(std::string_view text, std::size_t max_bytes = 200);

}  // namespace saddle
