// The optimiser's option table on the wire and through the C API: every
// row is a field of vopt.v1.OptimiserOptions of its name and type, every
// field a row; each row survives ToProto/FromProto and is refused outside
// its domain with the field's path; vopt_create_scene_with sets every row
// by name.
#include <gtest/gtest.h>

#include <google/protobuf/descriptor.h>

#include <set>
#include <string>

#include "option_rows.h"
#include "service_fixtures.h"
#include "vopt/client/c_api.h"
#include "vopt/engine/optimiser_table.h"
#include "vopt/wire/convert.h"

namespace vopt {
namespace {

using google::protobuf::FieldDescriptor;
namespace pb = ::vopt::v1;

std::string WrapperOf(engine::OptionType t) {
  switch (t) {
    case engine::OptionType::kInt:
      return "google.protobuf.Int32Value";
    case engine::OptionType::kDouble:
      return "google.protobuf.DoubleValue";
    case engine::OptionType::kBool:
      return "google.protobuf.BoolValue";
    case engine::OptionType::kChoice:
      return "";
  }
  return "?";
}

TEST(OptimiserTableWire, EveryRowIsAFieldAndEveryFieldARow) {
  const auto* d = pb::OptimiserOptions::descriptor();
  std::set<std::string> rows;
  for (const auto& r : engine::OptimiserOptionTable()) {
    rows.insert(r.spec.name);
    const FieldDescriptor* f = d->FindFieldByName(r.spec.name);
    ASSERT_NE(f, nullptr) << r.spec.name << " has no wire field";
    if (r.spec.type == engine::OptionType::kChoice) {
      ASSERT_EQ(f->type(), FieldDescriptor::TYPE_ENUM) << r.spec.name;
      const auto* e = f->enum_type();
      ASSERT_EQ(e->value_count(), static_cast<int>(r.spec.choices.size()) + 1) << r.spec.name;
      for (size_t i = 0; i < r.spec.choices.size(); ++i) {
        std::string want = e->name();  // Objective -> OBJECTIVE_MAXIMIZE
        for (char& ch : want) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
        want += "_";
        for (const char* ch = r.spec.choices[i]; *ch; ++ch) want += static_cast<char>(std::toupper(*ch));
        EXPECT_EQ(e->value(static_cast<int>(i) + 1)->name(), want);
        EXPECT_EQ(e->value(static_cast<int>(i) + 1)->number(), static_cast<int>(i) + 1);
      }
    } else {
      ASSERT_EQ(f->type(), FieldDescriptor::TYPE_MESSAGE) << r.spec.name;
      EXPECT_EQ(f->message_type()->full_name(), WrapperOf(r.spec.type)) << r.spec.name;
    }
  }
  for (int i = 0; i < d->field_count(); ++i) EXPECT_TRUE(rows.count(d->field(i)->name())) << d->field(i)->name();
}

TEST(OptimiserTableWire, EveryRowRoundTripsAndIsCheckedWithItsPath) {
  for (const auto& r : engine::OptimiserOptionTable()) {
    SCOPED_TRACE(r.spec.name);
    engine::OptimiserOverrides ov;
    r.set_override(ov, testing::NonDefault(r));
    const pb::OptimiserOptions m = wire::ToProto(ov);
    auto back = wire::FromProto(m, "config.optimiser");
    ASSERT_TRUE(back.ok()) << back.status().ToString();
    ASSERT_TRUE(r.get_override(*back));
    EXPECT_EQ(*r.get_override(*back), testing::NonDefault(r));
    EXPECT_TRUE(wire::FromProto(pb::OptimiserOptions{}, "o")->empty());
    if (r.spec.type == engine::OptionType::kBool || r.spec.type == engine::OptionType::kChoice) continue;
    for (double bad : testing::OutOfDomain(r)) {
      if (r.spec.type == engine::OptionType::kInt && (bad < -2147483648.0 || bad > 2147483647.0)) continue;
      engine::OptimiserOverrides b;
      r.set_override(b, bad);
      auto refused = wire::FromProto(wire::ToProto(b), "config.optimiser");
      ASSERT_FALSE(refused.ok()) << bad;
      EXPECT_EQ(refused.status().message().rfind("config.optimiser." + std::string(r.spec.name) + " ", 0), 0u)
          << refused.status().message();
    }
  }
}

// A choice row's unknown wire number is refused as sent, naming the field
// and the enum's values (the objective's and the metric's alike).
TEST(OptimiserTableWire, UnknownChoicesAreRefusedWithTheirWireNumber) {
  pb::OptimiserOptions m;
  m.set_metric(static_cast<pb::Metric>(99));
  auto r = wire::FromProto(m, "config.optimiser");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().message().rfind("config.optimiser.metric 99 invalid: unknown enum value (expected "
                                       "METRIC_UNSPECIFIED, METRIC_DATA_COLOUR_MI",
                                       0),
            0u)
      << r.status().message();
  pb::OptimiserOptions o;
  o.set_objective(static_cast<pb::Objective>(7));
  r = wire::FromProto(o, "q");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().message().rfind("q.objective 7 invalid: unknown enum value", 0), 0u) << r.status().message();
}

TEST(OptimiserTableCApi, CreateSceneWithSetsEveryRowByName) {
  auto server = testing::StartServer();
  ASSERT_TRUE(server);
  vopt_client* c = vopt_connect(server->address().c_str(), nullptr);
  ASSERT_NE(c, nullptr);
  vopt_scene_options o;
  vopt_scene_options_init(&o);
  o.width = o.height = 16;
  std::string text;
  for (const auto& r : engine::OptimiserOptionTable()) {
    text += std::string(r.spec.name) + "=" + engine::ValueText(r.spec, testing::NonDefault(r)) + " ";
  }
  ASSERT_EQ(vopt_create_scene_with(c, "all", &o, text.c_str(), 0), 0) << vopt_last_error(c);
  auto info = testing::Connect(*server)->GetScene("all");
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  const engine::OptimiserOptions got = engine::ApplyOverrides(engine::OptimiserOptions{}, info->settings.optimiser);
  for (const auto& r : engine::OptimiserOptionTable()) {
    EXPECT_NEAR(r.get(got), testing::NonDefault(r), 1e-5) << r.spec.name;
  }
  EXPECT_EQ(vopt_create_scene_with(c, "bad", &o, "starts=4, coarse_views=-1", 0), 3);
  EXPECT_NE(std::string(vopt_last_error(c)).find("search: coarse_views -1 invalid: must be in [0, 1000000]"),
            std::string::npos)
      << vopt_last_error(c);
  EXPECT_FALSE(testing::Connect(*server)->GetScene("bad").ok());
  vopt_close(c);
}

}  // namespace
}  // namespace vopt
