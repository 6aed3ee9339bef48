#include "synth/articulation.h"

#include <set>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "synth/head_model.h"
#include "util/error.h"

namespace artiface::synth {
namespace {

Measures MeasuresOf(const std::string& item) {
  return Articulate(FindCorpusItem(item).target, DefaultBeadLayout()).measures;
}

TEST(Corpus, Has34DistinctItems) {
  const auto& corpus = ReferenceCorpus();
  ASSERT_EQ(corpus.size(), 34u);
  std::set<std::string> ids;
  for (const auto& it : corpus) ids.insert(it.id);
  EXPECT_EQ(ids.size(), 34u);
  EXPECT_TRUE(ids.count("aSa") && ids.count("uRu") && ids.count("9") && ids.count("ipi"));
  EXPECT_THROW(FindCorpusItem("xyz"), InputError);
}

TEST(Measures, FollowTheGeometryDefinitions) {
  const BeadLayout layout = DefaultBeadLayout();
  const Articulation a = Articulate(FindCorpusItem("a").target, layout);
  // Definitions of docs/geometry.md, recomputed from the named points.
  EXPECT_DOUBLE_EQ(a.measures.jaw_hei, a.incisor.z());
  EXPECT_DOUBLE_EQ(a.measures.jaw_adv, a.incisor.x());
  EXPECT_DOUBLE_EQ(a.measures.pro_top, a.lips[4].x());
  EXPECT_DOUBLE_EQ(a.measures.lip_hei, a.lips[19].z() - a.lips[26].z());
  EXPECT_DOUBLE_EQ(a.measures.lip_top, a.lips[19].z());
  EXPECT_DOUBLE_EQ(a.measures.lip_wid, a.lips[8].y() - a.lips[0].y());
  // Midline points are on the midline, commissures symmetric.
  for (int i : {4, 12, 19, 26}) EXPECT_NEAR(a.lips[i].y(), 0, 1e-12) << LipName(i);
  EXPECT_NEAR(a.lips[0].y(), -a.lips[8].y(), 1e-12);
  // The incisor is the splint pose applied to the splint-frame incisor.
  EXPECT_LT((a.incisor - a.head_from_splint * layout.incisor_in_splint_mm).norm(), 1e-12);
}

TEST(Measures, BehaveLikeSpeech) {
  const Measures a = MeasuresOf("a"), i = MeasuresOf("i"), u = MeasuresOf("u"),
                 apa = MeasuresOf("apa");
  EXPECT_LT(a.jaw_hei, i.jaw_hei - 8);  // /a/ opens the jaw
  EXPECT_GT(a.lip_hei, i.lip_hei);
  EXPECT_GT(u.pro_top, i.pro_top + 5);  // /u/ protrudes
  EXPECT_LT(u.lip_wid, i.lip_wid - 8);  // and narrows the lips
  EXPECT_EQ(apa.lip_hei, 0.0);          // bilabial closure
  EXPECT_GT(i.lip_hei, 2.0);
  // Opening the jaw lowers the incisor monotonically.
  ArticulationParams p = NeutralParams();
  double last = 1e9;
  for (double deg = 0; deg <= 15; deg += 3) {
    p.jaw_rotation_deg = deg;
    const double z = Articulate(p, DefaultBeadLayout()).incisor.z();
    EXPECT_LT(z, last);
    last = z;
  }
}

TEST(Session, IsDeterministicFromTheSeed) {
  const std::vector<std::string> items{"a", "i", "uSu"};
  const auto s1 = GenerateSession(items, 12, 42);
  const auto s2 = GenerateSession(items, 12, 42);
  const auto s3 = GenerateSession(items, 12, 43);
  ASSERT_EQ(s1.size(), 36u);
  bool differs = false;
  for (size_t f = 0; f < s1.size(); ++f) {
    EXPECT_EQ(s1[f].params.AsArray(), s2[f].params.AsArray());
    differs |= s1[f].params.AsArray() != s3[f].params.AsArray();
  }
  EXPECT_TRUE(differs);
  // Onset, plateau, offset per take, and the plateau near the item's target.
  EXPECT_EQ(s1[0].phase, "onset");
  EXPECT_EQ(s1[6].phase, "plateau");
  EXPECT_EQ(s1[11].phase, "offset");
  const double target = FindCorpusItem("a").target.jaw_rotation_deg;
  const double spread = ParameterStdDevs()[0];
  EXPECT_NEAR(s1[6].params.jaw_rotation_deg, target, 0.4 * spread);
  EXPECT_NEAR(s1[0].params.jaw_rotation_deg, NeutralParams().jaw_rotation_deg, 0.7 * spread);
  EXPECT_THROW(GenerateSession({"a"}, 2, 1), InputError);
}

TEST(Layout, BeadsSitOnTheSkinAndRoundTripThroughJson) {
  const BeadLayout layout = DefaultBeadLayout();
  ASSERT_EQ(layout.skin.size(), 32u);
  ASSERT_EQ(layout.references.size(), 3u);
  for (const auto& m : layout.skin) {
    // The bead's centre is one radius above the skin along the skin normal.
    const auto t = RayCastHead(m.rest_head_mm, -m.normal_head, 20);
    ASSERT_TRUE(t.has_value()) << m.name;
    EXPECT_NEAR(*t, layout.bead_diameter_mm / 2, 0.05) << m.name;
  }
  const BeadLayout back = BeadLayoutFromJson(BeadLayoutToJson(layout), "beads.json");
  ASSERT_EQ(back.skin.size(), 32u);
  EXPECT_LT((back.skin[7].rest_head_mm - layout.skin[7].rest_head_mm).norm(), 1e-9);
  EXPECT_EQ(back.splint[2].name, "splint3");
  EXPECT_EQ(back.splint_arms, layout.splint_arms);
  EXPECT_DOUBLE_EQ(back.splint_arm_width_mm, layout.splint_arm_width_mm);
  try {
    BeadLayoutFromJson("{\"format\": \"artiface-bead-layout\"}", "my_beads.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("my_beads.json"), std::string::npos);
  }
}

TEST(RigidFromPoints, RecoversAKnownHeadPose) {
  const BeadLayout layout = DefaultBeadLayout();
  calib::Rigid3 world_from_head;
  world_from_head.rotation =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1, -0.4).normalized()).toRotationMatrix();
  world_from_head.translation = Eigen::Vector3d(-100, 4, 520);
  std::vector<Eigen::Vector3d> head, world;
  for (const auto& m : layout.references) {
    head.push_back(m.rest_head_mm);
    world.push_back(world_from_head * m.rest_head_mm);
  }
  const calib::Rigid3 est = RigidFromPoints(head, world);
  EXPECT_LT((est.rotation - world_from_head.rotation).norm(), 1e-9);
  EXPECT_LT((est.translation - world_from_head.translation).norm(), 1e-7);
}

}  // namespace
}  // namespace artiface::synth
