// The reader of the project's own JSON files refuses what the parser would take silently.
#include <gtest/gtest.h>

#include <sar/geo/json_node.hpp>

using namespace sar;

namespace {
std::string refusal(const std::string& text) {
  try {
    (void)geo::parse_json(text, "m.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

// A key given twice in one object: the parser keeps the last, so a mission's second value would
// win without a word. Refused, naming the file and the key, at any depth; the same key in two
// objects is fine.
TEST(ParseJson, AKeyTwiceInOneObjectIsRefused) {
  EXPECT_EQ(refusal(R"({"altitude_m": 40, "altitude_m": 400})"), R"(m.json: key "altitude_m" appears twice in one object)");
  EXPECT_NE(refusal(R"({"a": [1, {"b": {"c": 1, "c": 2}}]})").find(R"(key "c" appears twice)"), std::string::npos);
  EXPECT_NE(refusal(R"({"a": {"x": 1}, "b": [{"y": 1}, {"y": 2, "z": {"y": 3}}], "a": 2})").find(R"(key "a")"),
            std::string::npos);
  EXPECT_NE(refusal(R"({"n\u0061me": 1, "name": 2})").find(R"(key "name")"), std::string::npos);  // escapes decoded
  // The key in the message: control characters escaped, a long one cut short.
  EXPECT_NE(refusal("{\"a\\u001b[2Jb\": 1, \"a\\u001b[2Jb\": 2}").find(R"(key "a\u001b[2Jb")"), std::string::npos);
  const std::string long_key(5000, 'k');
  EXPECT_LT(refusal("{\"" + long_key + "\": 1, \"" + long_key + "\": 2}").size(), 120u);
  const nlohmann::json ok = geo::parse_json(R"({"a": {"x": 1}, "b": [{"x": 1}, {"x": 2, "z": {"x": 3}}], "x": 4})", "m.json");
  EXPECT_EQ(ok["b"][1]["z"]["x"], 3);
  EXPECT_EQ(ok["x"], 4);
}

// Nesting deeper than any file of ours needs is refused before it is built (serialising it
// again would overflow the stack).
TEST(ParseJson, DeepNestingIsRefused) {
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  EXPECT_NE(refusal(deep).find("m.json: nested deeper than 64 levels"), std::string::npos);
  EXPECT_NE(refusal("{\"a\": 1e999}").find("m.json: not valid JSON"), std::string::npos);
}

// A file saved as UTF-16 (Windows Notepad's "Unicode") is named as such, with or without its BOM.
TEST(ParseJson, Utf16TextIsNamed) {
  const std::string little = std::string("\xFF\xFE{\0}\0", 6), big = std::string("\0{\0}", 4);
  EXPECT_EQ(refusal(little), "m.json: UTF-16 (or UTF-32) text; JSON files must be UTF-8");
  EXPECT_EQ(refusal(big), "m.json: UTF-16 (or UTF-32) text; JSON files must be UTF-8");
  EXPECT_EQ(geo::parse_json("\xEF\xBB\xBF{\"a\": 1}", "m.json")["a"], 1);  // a UTF-8 BOM is fine
}

// The parser takes a NUL byte for the end of the text: a second document after one would be
// dropped unread, so a NUL anywhere is refused, with its offset.
TEST(ParseJson, ANulByteIsRefusedWithItsOffset) {
  EXPECT_EQ(refusal(std::string("{\"a\": 1}\0{\"no_fly\": 1}", 21)), "m.json: a NUL byte at offset 8; not JSON text");
  EXPECT_EQ(refusal(std::string("{\"a\": \0 1}", 10)), "m.json: a NUL byte at offset 6; not JSON text");
}
