// saddle::printable: what reaches a terminal from a file name or a header value.
#include <gtest/gtest.h>

#include <string>

#include "saddle/error.hpp"
#include "saddle/printable.hpp"

namespace saddle {
namespace {

TEST(Printable, KeepsPrintableAsciiAndUtf8) {
  EXPECT_EQ(printable("scan 01.nrrd"), "scan 01.nrrd");
  EXPECT_EQ(printable("B\xc3\xbc" "cher/\xe6\x97\xa5\xe6\x9c\xac.raw"), "B\xc3\xbc" "cher/\xe6\x97\xa5\xe6\x9c\xac.raw");
  EXPECT_EQ(printable("a\\x1b"), "a\\x1b") << "already escaped text is unchanged";
}

TEST(Printable, EscapesControlCharactersAndBytesThatAreNotUtf8) {
  EXPECT_EQ(printable("a\x1b[31mb\x07\n\t\x7f"), "a\\x1b[31mb\\x07\\x0a\\x09\\x7f");
  EXPECT_EQ(printable("\xc2\x9b" "2J"), "\\xc2\\x9b2J") << "C1 control U+009B (CSI)";
  EXPECT_EQ(printable("\xff\xfe"), "\\xff\\xfe");
  EXPECT_EQ(printable("\xc3"), "\\xc3") << "a sequence cut short";
  EXPECT_EQ(printable("\xc0\xaf"), "\\xc0\\xaf") << "an overlong form";
  EXPECT_EQ(printable("\xed\xa0\x80"), "\\xed\\xa0\\x80") << "a surrogate";
  EXPECT_EQ(printable(std::string("a\0b", 3)), "a\\x00b");
}

TEST(Printable, CutsLongTextWithAnEllipsis) {
  EXPECT_EQ(printable(std::string(300, 'x'), 10), "xxxxxxxxxx...");
  EXPECT_EQ(printable(std::string(10, 'x'), 10), "xxxxxxxxxx");
  EXPECT_EQ(printable(std::string(200, 'y')).size(), 200u);
  EXPECT_EQ(printable(std::string(201, 'y')).size(), 203u);
}

TEST(Printable, EveryErrorEscapesAndCutsItsParts) {
  const Error e(ErrorCode::bad_input, "in\x1b[2Jput.raw", std::string(5000, 'p') + "\x1b", "h\x07");
  EXPECT_EQ(e.context(), "in\\x1b[2Jput.raw");
  EXPECT_EQ(e.problem(), std::string(1024, 'p') + "...");
  EXPECT_EQ(e.hint(), "h\\x07");
  EXPECT_EQ(std::string(e.what()), "in\\x1b[2Jput.raw: " + std::string(1024, 'p') + "... (hint: h\\x07)");
}

}  // namespace
}  // namespace saddle
