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
  EXPECT_EQ(refusal(R"({"altitude_m": 40, "altitude_m": 400})"), "m.json: key 'altitude_m' appears twice in one object");
  EXPECT_NE(refusal(R"({"a": [1, {"b": {"c": 1, "c": 2}}]})").find("key 'c' appears twice"), std::string::npos);
  EXPECT_NE(refusal(R"({"a": {"x": 1}, "b": [{"y": 1}, {"y": 2, "z": {"y": 3}}], "a": 2})").find("key 'a'"),
            std::string::npos);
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
