// The steering options' table (model/steering_table.h) through each layer:
// every row is a field of vopt.v1.SteeringOptions of its name and every
// field a row; each row survives the wire both ways; the scene core's check
// refuses a value outside a row's domain naming its path; the defaults are
// a scene's.
#include <gtest/gtest.h>

#include <google/protobuf/descriptor.h>

#include <set>
#include <string>

#include "option_rows.h"
#include "vopt/core/scene_settings.h"
#include "vopt/model/steering_table.h"
#include "vopt/wire/convert.h"

namespace vopt {
namespace {

using google::protobuf::FieldDescriptor;
namespace pb = ::vopt::v1;

TEST(SteeringTable, EveryRowIsAFieldAndEveryFieldARow) {
  const auto* d = pb::SteeringOptions::descriptor();
  std::set<std::string> rows;
  for (const auto& r : model::SteeringOptionTable()) {
    rows.insert(r.spec.name);
    EXPECT_EQ(model::FindSteeringOption(r.spec.name), &r);
    const FieldDescriptor* f = d->FindFieldByName(r.spec.name);
    ASSERT_NE(f, nullptr) << r.spec.name << " has no wire field";
    const FieldDescriptor* value = f->message_type() ? f->message_type()->FindFieldByName("value") : f;
    ASSERT_NE(value, nullptr) << r.spec.name;
    EXPECT_EQ(value->cpp_type(), r.spec.type == engine::OptionType::kInt ? FieldDescriptor::CPPTYPE_INT32
                                                                         : FieldDescriptor::CPPTYPE_DOUBLE)
        << r.spec.name;
  }
  for (int i = 0; i < d->field_count(); ++i) EXPECT_TRUE(rows.count(d->field(i)->name())) << d->field(i)->name();
  EXPECT_EQ(model::FindSteeringOption("turn"), nullptr);
}

TEST(SteeringTable, DefaultsAreInTheirDomainAndTheScenesOwn) {
  const model::SteeringOptions d = model::SceneSettings{}.steering;
  for (const auto& r : model::SteeringOptionTable()) {
    EXPECT_TRUE(engine::CheckValue(r.spec, r.get(d), r.spec.name).ok()) << r.spec.name;
  }
  EXPECT_EQ(model::FindSteeringOption("max_turn_deg")->get(d), model::kDefaultMaxTurnDeg);
}

TEST(SteeringTable, EveryRowRoundTripsTheWireAndIsCheckedWithItsPath) {
  for (const auto& r : model::SteeringOptionTable()) {
    SCOPED_TRACE(r.spec.name);
    model::SceneSettings s = model::DefaultSceneSettings();
    r.set(s.steering, testing::NonDefault(r));
    auto back = wire::FromProto(wire::ToProto(s), "config");
    ASSERT_TRUE(back.ok()) << back.status().ToString();
    EXPECT_EQ(r.get(back->steering), testing::NonDefault(r));
    for (const auto& other : model::SteeringOptionTable()) {
      if (&other != &r) EXPECT_EQ(other.get(back->steering), other.get(s.steering)) << other.spec.name;
    }
    ASSERT_TRUE(core::ValidateSceneSettings(*back).ok());
    for (double bad : testing::OutOfDomain(r)) {
      model::SceneSettings b = model::DefaultSceneSettings();
      r.set(b.steering, bad);
      const auto refused = core::ValidateSceneSettings(b);
      ASSERT_FALSE(refused.ok()) << bad;
      EXPECT_EQ(refused.message().rfind("config.steering." + std::string(r.spec.name) + " ", 0), 0u)
          << refused.message();
    }
  }
}

}  // namespace
}  // namespace vopt
