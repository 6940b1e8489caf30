#include <sar/detection/classifier.hpp>
#include <sar/detection/saliency.hpp>
#include <sar/detection/thermal.hpp>

#include "test_data.hpp"

#include <gtest/gtest.h>

namespace sar::detection {
namespace {

TEST(Parameters, EveryKeyIsDocumented) {
  const std::string doc = sar::test::read_text(std::filesystem::path(SAR_SOURCE_DIR) / "docs/detection-config.md");
  ASSERT_FALSE(doc.empty());
  for (const auto& p : thermal_parameters()) EXPECT_NE(doc.find(std::string("`") + p.key + "`"), std::string::npos) << p.key;
  for (const auto& p : classifier_parameters())
    EXPECT_NE(doc.find(std::string("`") + p.key + "`"), std::string::npos) << p.key;
  for (const auto& p : saliency_parameters())
    EXPECT_NE(doc.find(std::string("`") + p.key + "`"), std::string::npos) << p.key;
}

// The saliency rule's keys are db::SaliencyRule's: the detector's table takes them, ranges and
// meaning included, and the defaults are the rule's.
TEST(Parameters, TheSaliencyRuleIsDeclaredOnce) {
  const auto& rule = db::saliency_rule_parameters();
  ASSERT_EQ(rule.size(), 4u);
  for (const auto& r : rule) {
    const auto& p = geo::parameter(saliency_parameters(), r.key);
    EXPECT_EQ(p.doc, r.doc) << r.key;
    EXPECT_EQ(p.min_value, r.min_value) << r.key;
    EXPECT_EQ(p.max_value, r.max_value) << r.key;
    EXPECT_EQ(p.get(SaliencyConfig{}), r.get(db::SaliencyRule{})) << r.key;
  }
  SaliencyConfig c;
  apply_parameters(saliency_parameters(), nlohmann::json::parse(R"({"merge_radius_m": 7, "max_gap_s": 2})"), "s", c);
  EXPECT_EQ(c.rule().merge_radius_m, 7.0);
  EXPECT_THROW(apply_parameters(saliency_parameters(), nlohmann::json::parse(R"({"p_body_threshold": 2})"), "s", c),
               InputError);
}

TEST(Parameters, DefaultsLieInTheirRanges) {
  EXPECT_NO_THROW(validate_parameters(thermal_parameters(), ThermalConfig{}, "t"));
  EXPECT_NO_THROW(validate_parameters(classifier_parameters(), ClassifierConfig{}, "c"));
}

TEST(Parameters, JsonErrorsNameTheKeyPath) {
  ThermalConfig c;
  auto message = [&](const char* text) {
    try {
      apply_parameters(thermal_parameters(), nlohmann::json::parse(text), "mission.detection.thermal", c);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(R"({"bogus": 1})").find("mission.detection.thermal.bogus: unknown key"), std::string::npos);
  EXPECT_NE(message(R"({"min_area_px": 2.5})").find("min_area_px: expected an integer"), std::string::npos);
  EXPECT_NE(message(R"({"min_axis_ratio": "x"})").find("min_axis_ratio: expected a number"), std::string::npos);
  EXPECT_NE(message(R"({"max_major_m": 99})").find("max_major_m: 99"), std::string::npos);
  apply_parameters(thermal_parameters(), nlohmann::json::parse(R"({"max_major_m": 3.0, "reject_border": false})"), "t",
                   c);
  EXPECT_DOUBLE_EQ(c.max_major_m, 3.0);
  EXPECT_FALSE(c.reject_border);
}

}  // namespace
}  // namespace sar::detection
