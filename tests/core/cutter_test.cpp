#include "core/cutter.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "core/errors.h"

namespace voxcam {
namespace {

constexpr double kTol = 1e-12;

double cotDeg(double deg) { return 1.0 / std::tan(degToRad(deg)); }

// n radii evenly over [0, rmax], both ends included.
std::vector<double> radii(double rmax, int n = 200) {
  std::vector<double> out;
  for (int i = 0; i < n; ++i) out.push_back(rmax * i / (n - 1));
  return out;
}

TEST(CutterProfile, BallMatchesSphere) {
  for (double d : {6.0, 1.0, 12.7}) {
    const Cutter c = Cutter::ball(d);
    const double R = d / 2;
    EXPECT_EQ(c.kind(), CutterKind::Ball);
    EXPECT_NEAR(c.radius(), R, kTol);
    EXPECT_NEAR(c.profileHeight(), R, kTol);
    for (double r : radii(R)) EXPECT_NEAR(c.heightAt(r), R - std::sqrt(R * R - r * r), kTol) << r;
    EXPECT_EQ(c.heightAt(R * 1.0001), kInf);
    EXPECT_NEAR(c.heightAt(-0.5 * R), c.heightAt(0.5 * R), kTol);  // radial distance, sign-free
  }
}

TEST(CutterProfile, FlatIsZeroUpToTheRadius) {
  const Cutter c = Cutter::flat(10);
  EXPECT_NEAR(c.radius(), 5, kTol);
  EXPECT_EQ(c.profileHeight(), 0);
  for (double r : radii(5)) EXPECT_EQ(c.heightAt(r), 0) << r;
  EXPECT_EQ(c.heightAt(5.001), kInf);
}

TEST(CutterProfile, BullIsFlatThenTorus) {
  const double D = 10, rc = 2, R1 = D / 2 - rc;
  const Cutter c = Cutter::bull(D, rc);
  EXPECT_NEAR(c.radius(), 5, kTol);
  EXPECT_NEAR(c.profileHeight(), rc, kTol);
  for (double r : radii(D / 2)) {
    const double truth = r <= R1 ? 0 : rc - std::sqrt(rc * rc - (r - R1) * (r - R1));
    EXPECT_NEAR(c.heightAt(r), truth, kTol) << r;
  }
}

TEST(CutterProfile, VeeIsACone) {
  for (double angle : {30.0, 60.0, 90.0, 120.0, 170.0}) {
    const Cutter c = Cutter::vee(6, angle);
    EXPECT_NEAR(c.radius(), 3, kTol);
    EXPECT_NEAR(c.profileHeight(), 3 * cotDeg(angle / 2), 1e-12 * c.profileHeight());
    for (double r : radii(3)) EXPECT_NEAR(c.heightAt(r), r * cotDeg(angle / 2), kTol * 10) << r;
  }
}

TEST(CutterProfile, DrillIsAConeWithThePointAngle) {
  const Cutter c = Cutter::drill(5);
  EXPECT_EQ(c.kind(), CutterKind::Drill);
  for (double r : radii(2.5)) EXPECT_NEAR(c.heightAt(r), r * cotDeg(59), kTol) << r;
  const Cutter d = Cutter::drill(5, 140);
  EXPECT_NEAR(d.profileHeight(), 2.5 * cotDeg(70), kTol);
}

TEST(CutterProfile, TaperIsFlatTipThenCone) {
  // taper:6:1:10 = tip diameter 1, included angle 10° (5° per side), up to diameter 6.
  const Cutter c = Cutter::taper(6, 1, 10);
  const double t = std::tan(degToRad(5));
  EXPECT_NEAR(c.radius(), 3, kTol);
  EXPECT_NEAR(c.profileHeight(), 2.5 / t, 1e-12 * 30);
  for (double r : radii(3)) {
    const double truth = r <= 0.5 ? 0 : (r - 0.5) / t;
    EXPECT_NEAR(c.heightAt(r), truth, 1e-11) << r;
  }
  // The default flute reaches at least the top of the long cone.
  EXPECT_NEAR(c.fluteLength(), c.profileHeight(), 1e-12);
}

// The paper's eq. 4.7 sampled directly: every (a1, φ, a2) point lies on heightAt.
TEST(CutterProfile, GeneralizedFollowsEquation47) {
  const CutterParams p{.R1 = 1.2, .R2 = 0.8, .beta1 = degToRad(12), .beta2 = degToRad(20), .L = 3};
  const Cutter c = Cutter::generalized(p);
  auto point = [&](double a1, double phi, double a2) {
    const double r =
        a1 * p.R1 + p.R2 * (std::sin(phi) - std::sin(p.beta1)) + a2 * p.L * std::tan(p.beta2);
    const double z =
        a1 * p.R1 * std::tan(p.beta1) + p.R2 * (std::cos(p.beta1) - std::cos(phi)) + a2 * p.L;
    return std::pair{r, z};
  };
  const double phiTop = kPi / 2 - p.beta2;
  for (int i = 0; i <= 100; ++i) {
    const double u = i / 100.0;
    for (auto [r, z] : {point(u, p.beta1, 0), point(1, p.beta1 + u * (phiTop - p.beta1), 0),
                        point(1, phiTop, u)}) {
      EXPECT_NEAR(c.heightAt(r), z, kTol) << r;
      EXPECT_NEAR(c.widthAt(z), r, 1e-11) << z;
    }
  }
  const auto [rTop, zTop] = point(1, phiTop, 1);
  EXPECT_NEAR(c.radius(), rTop, kTol);
  EXPECT_NEAR(c.profileHeight(), zTop, kTol);
  // Monotone and continuous across the breakpoints.
  double prev = -1;
  for (double r : radii(c.radius(), 2000)) {
    const double h = c.heightAt(r);
    EXPECT_GE(h, prev);
    if (prev >= 0) {
      EXPECT_LT(h - prev, 0.02);
    }  // steepest slope cot 20° ≈ 2.75 over 0.0025 mm
    prev = h;
  }
}

TEST(CutterProfile, GeneralizedReproducesEachPreset) {
  struct Case {
    Cutter preset;
    CutterParams p;
  };
  const std::vector<Case> cases = {
      {Cutter::flat(8), {.R1 = 4}},
      {Cutter::ball(6), {.R2 = 3}},
      {Cutter::bull(10, 1.5), {.R1 = 3.5, .R2 = 1.5}},
      {Cutter::vee(6, 90), {.R1 = 3, .beta1 = degToRad(45)}},
      {Cutter::vee(4, 60), {.R1 = 2, .beta1 = degToRad(60)}},
      {Cutter::drill(5), {.R1 = 2.5, .beta1 = degToRad(31)}},
      {Cutter::taper(6, 1, 10),
       {.R1 = 0.5, .beta2 = degToRad(5), .L = 2.5 / std::tan(degToRad(5))}},
  };
  for (const Case& k : cases) {
    const Cutter g = Cutter::generalized(k.p);
    SCOPED_TRACE(k.preset.describe());
    EXPECT_NEAR(g.radius(), k.preset.radius(), kTol);
    EXPECT_NEAR(g.profileHeight(), k.preset.profileHeight(), kTol);
    for (double r : radii(k.preset.radius()))
      EXPECT_NEAR(g.heightAt(r), k.preset.heightAt(r), kTol);
  }
}

TEST(CutterProfile, WidthAtInvertsHeightAt) {
  const std::vector<Cutter> tools = {
      Cutter::ball(6), Cutter::bull(10, 2), Cutter::vee(6, 60), Cutter::taper(6, 1, 20),
      Cutter::generalized(
          {.R1 = 1, .R2 = 1, .beta1 = degToRad(10), .beta2 = degToRad(15), .L = 3})};
  for (const Cutter& c : tools) {
    SCOPED_TRACE(c.describe());
    const double H = c.profileHeight();
    for (int i = 1; i < 200; ++i) {
      const double h = H * i / 200.0;
      EXPECT_NEAR(c.heightAt(c.widthAt(h)), h, 1e-9) << h;
    }
    // Where the profile rises strictly (beyond any flat bottom) heightAt is invertible.
    const double rFlat = c.params().beta1 == 0 ? c.params().R1 : 0;
    for (int i = 1; i <= 200; ++i) {
      const double r = rFlat + (c.radius() - rFlat) * i / 200.0;
      EXPECT_NEAR(c.widthAt(c.heightAt(r)), r, 1e-9) << r;
    }
    EXPECT_EQ(c.widthAt(H + 1), c.radius());
    EXPECT_EQ(c.widthAt(-1), 0);
  }
  EXPECT_NEAR(Cutter::flat(10).widthAt(0), 5, kTol);
  EXPECT_NEAR(Cutter::bull(10, 2).widthAt(0), 3, kTol);
  EXPECT_NEAR(Cutter::ball(6).widthAt(3), 3, kTol);
  EXPECT_NEAR(Cutter::ball(6).widthAt(0), 0, kTol);
}

TEST(CutterDefaults, FluteShankAndLength) {
  Cutter c = Cutter::ball(6);
  EXPECT_NEAR(c.fluteLength(), 24, kTol);  // 4·D
  EXPECT_NEAR(c.shankRadius(), 3, kTol);
  EXPECT_NEAR(c.length(), 36, kTol);  // flute + 2·D
  c.setFluteLength(25);
  EXPECT_NEAR(c.length(), 37, kTol);
  c.setShank(2, 50);
  EXPECT_EQ(c.shankRadius(), 2);
  EXPECT_EQ(c.length(), 50);
  c.setFluteLength(30);
  EXPECT_EQ(c.length(), 50);  // an explicit length stays
  EXPECT_THROW(c.setFluteLength(60), InputError);
  EXPECT_THROW(c.setFluteLength(2.9), InputError);  // below the 3 mm ball
  EXPECT_THROW(c.setShank(0, 50), InputError);
  EXPECT_THROW(c.setShank(2, 10), InputError);
  EXPECT_EQ(Cutter::ball(6).describe(), "ball D6 flute 24");
  EXPECT_EQ(c.describe(), "ball D6 flute 30 shank D4");
}

TEST(CutterDefaults, ImpossibleToolsAreInputErrors) {
  EXPECT_THROW(Cutter::flat(0), InputError);
  EXPECT_THROW(Cutter::ball(-1), InputError);
  EXPECT_THROW(Cutter::ball(std::nan("")), InputError);
  EXPECT_THROW(Cutter::flat(kInf), InputError);
  EXPECT_THROW(Cutter::bull(6, 3.0001), InputError);
  EXPECT_THROW(Cutter::bull(6, -0.1), InputError);
  EXPECT_THROW(Cutter::vee(6, 0), InputError);
  EXPECT_THROW(Cutter::vee(6, 180), InputError);
  EXPECT_THROW(Cutter::drill(6, 200), InputError);
  EXPECT_THROW(Cutter::taper(6, 6, 10), InputError);
  EXPECT_THROW(Cutter::taper(6, -1, 10), InputError);
  EXPECT_THROW(Cutter::taper(6, 1, 0), InputError);
  EXPECT_THROW(Cutter::generalized({}), InputError);  // no radius at all
  EXPECT_THROW(Cutter::generalized({.R1 = -1, .R2 = 2}), InputError);
  EXPECT_THROW(Cutter::generalized({.R1 = 1, .beta1 = kPi / 2}), InputError);
  EXPECT_THROW(Cutter::generalized({.R1 = 1, .R2 = 1, .beta1 = 1.0, .beta2 = 1.0}), InputError);
  EXPECT_THROW(Cutter::generalized({.R1 = 1, .L = -1}), InputError);
  EXPECT_NO_THROW(Cutter::bull(6, 3));  // a bull with r = D/2 is a ball
  EXPECT_NO_THROW(Cutter::bull(6, 0));  // and with r = 0 a flat
}

// Ball analytic body: sphere of radius R centred at z = R below, cylinder r ≤ R above, flat top.
double ballTruth(double r, double z, double R, double H) {
  if (z <= R) return std::hypot(r, z - R) - R;
  if (z <= H) return r - R > 0 ? r - R : std::max(r - R, z - H);
  return r <= R ? z - H : std::hypot(r - R, z - H);
}

// Flat analytic body: the box [−R, R] × [0, H] in the meridian plane.
double flatTruth(double r, double z, double R, double H) {
  const double qr = std::abs(r) - R, qz = std::abs(z - H / 2) - H / 2;
  return std::hypot(std::max(qr, 0.0), std::max(qz, 0.0)) + std::min(std::max(qr, qz), 0.0);
}

TEST(CutterDistance, BallAtRandomPosesMatchesAnalyticBody) {
  Cutter c = Cutter::ball(6);
  c.setFluteLength(20);
  const double R = 3, H = c.length();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  int inside = 0;
  for (int i = 0; i < 20000; ++i) {
    const Vec3d tip(u(rng) * 10, u(rng) * 10, u(rng) * 10);
    const Vec3d axis = Vec3d(u(rng), u(rng), u(rng) + 1.5).normalized();
    const Vec3d ex = axis.unitOrthogonal(), ey = axis.cross(ex);
    const double r = (u(rng) + 1) * 2 * R, theta = u(rng) * kPi, z = (u(rng) + 1) * (H + 4) / 2 - 2;
    const Vec3d p = tip + r * (std::cos(theta) * ex + std::sin(theta) * ey) + z * axis;
    const double truth = ballTruth(r, z, R, H);
    const double d = c.signedDistance(p, tip, axis);
    ASSERT_NEAR(d, truth, 1e-9) << "r " << r << " z " << z;
    if (std::abs(truth) > 1e-9) {
      ASSERT_EQ(d < 0, truth < 0);
    }
    inside += truth < 0;
  }
  EXPECT_GT(inside, 3000);  // the sample really probes both sides
  EXPECT_NEAR(c.signedDistance(Vec3d(0, 0, -1), Vec3d::Zero()), 1, kTol);
  EXPECT_NEAR(c.signedDistance(Vec3d(0, 0, 3), Vec3d::Zero()), -3, kTol);  // ball centre
}

TEST(CutterDistance, FlatMatchesCylinder) {
  const Cutter c = Cutter::flat(8);
  const double R = 4, H = c.length();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  for (int i = 0; i < 20000; ++i) {
    const double r = u(rng) * 3 * R, z = u(rng) * (H + 4) - 2;
    const double truth = flatTruth(r, z, R, H);
    ASSERT_NEAR(c.signedDistanceLocal(r, z), truth, 1e-9) << "r " << r << " z " << z;
  }
}

TEST(CutterDistance, ShankAboveTheFlutes) {
  Cutter c = Cutter::flat(6);
  c.setFluteLength(20);
  c.setShank(2, 40);
  EXPECT_NEAR(c.signedDistanceLocal(2.5, 30), 0.5, kTol);
  EXPECT_NEAR(c.signedDistanceLocal(1, 30), -1, kTol);
  EXPECT_NEAR(c.signedDistanceLocal(1, 21), -1, kTol);
  EXPECT_NEAR(c.signedDistanceLocal(2.5, 20.3), 0.3, kTol);
  EXPECT_NEAR(c.signedDistanceLocal(2.9, 19), -0.1, kTol);
  EXPECT_NEAR(c.signedDistanceLocal(0, 45), 5, kTol);
  EXPECT_NEAR(c.signedDistanceLocal(3.5, 20.5), std::sqrt(0.5), kTol);
  // A wider shank: the step faces down.
  Cutter w = Cutter::flat(6);
  w.setFluteLength(20);
  w.setShank(5, 40);
  EXPECT_NEAR(w.signedDistanceLocal(4, 19), 1, kTol);
  EXPECT_NEAR(w.signedDistanceLocal(4, 21), -1, kTol);
  EXPECT_NEAR(w.signedDistanceLocal(6, 30), 1, kTol);
}

TEST(CutterDistance, VeeAndBullSpotValues) {
  const Cutter v = Cutter::vee(6, 90);
  EXPECT_NEAR(v.signedDistanceLocal(0, -1), 1, kTol);
  EXPECT_NEAR(v.signedDistanceLocal(0, 1), -std::sqrt(0.5), kTol);
  EXPECT_NEAR(v.signedDistanceLocal(2, 0), std::sqrt(2.0), kTol);  // below the 45° flank
  const Cutter b = Cutter::bull(10, 2);                            // R1 = 3, corner centre (3, 2)
  const double s = std::sqrt(0.5);
  EXPECT_NEAR(b.signedDistanceLocal(3 + 4 * s, 2 - 4 * s), 2, kTol);
  EXPECT_NEAR(b.signedDistanceLocal(3 + 1 * s, 2 - 1 * s), -1, kTol);
  EXPECT_NEAR(b.signedDistanceLocal(3, 2), -2, kTol);
  EXPECT_NEAR(b.signedDistanceLocal(1, -0.5), 0.5, kTol);  // under the flat bottom
}

TEST(CutterParse, EveryFormOfTheContract) {
  Cutter c = Cutter::parse("ball:6");
  EXPECT_EQ(c.kind(), CutterKind::Ball);
  EXPECT_NEAR(c.radius(), 3, kTol);
  c = Cutter::parse("flat:10");
  EXPECT_EQ(c.kind(), CutterKind::Flat);
  EXPECT_NEAR(c.params().R1, 5, kTol);
  c = Cutter::parse("bull:10:1");
  EXPECT_EQ(c.kind(), CutterKind::Bull);
  EXPECT_NEAR(c.params().R1, 4, kTol);
  EXPECT_NEAR(c.params().R2, 1, kTol);
  c = Cutter::parse("vee:6:90");
  EXPECT_EQ(c.kind(), CutterKind::Vee);
  EXPECT_NEAR(c.profileHeight(), 3, kTol);
  c = Cutter::parse("taper:6:1:10");
  EXPECT_EQ(c.kind(), CutterKind::Taper);
  EXPECT_NEAR(c.params().R1, 0.5, kTol);
  EXPECT_NEAR(c.params().beta2, degToRad(5), kTol);
  c = Cutter::parse("drill:5");
  EXPECT_EQ(c.kind(), CutterKind::Drill);
  EXPECT_NEAR(c.params().beta1, degToRad(31), kTol);
  c = Cutter::parse("drill:5:135");
  EXPECT_NEAR(c.params().beta1, degToRad(22.5), kTol);
  c = Cutter::parse("ball:6:@25");
  EXPECT_EQ(c.fluteLength(), 25);
  EXPECT_EQ(c.describe(), "ball D6 flute 25");
  EXPECT_EQ(Cutter::parse("ball:6@25").fluteLength(), 25);
  EXPECT_EQ(Cutter::parse("  flat:3.175  ").diameter(), 3.175);
  c = Cutter::parse(R"j({"R1":1,"R2":0.5,"beta1_deg":10,"beta2_deg":5,"L":4})j");
  EXPECT_EQ(c.kind(), CutterKind::Generalized);
  EXPECT_EQ(c.params().R1, 1);
  EXPECT_EQ(c.params().R2, 0.5);
  EXPECT_NEAR(c.params().beta1, degToRad(10), kTol);
  EXPECT_NEAR(c.params().beta2, degToRad(5), kTol);
  EXPECT_EQ(c.params().L, 4);
  EXPECT_EQ(Cutter::parse(R"j({"R2": 3}@30)j").fluteLength(), 30);
  EXPECT_EQ(Cutter::parse(R"j({"R1": 2, "flute_length": 12})j").fluteLength(), 12);
  // The JSON ball is the preset ball.
  const Cutter j = Cutter::parse(R"j({"R1":0,"R2":3,"beta1_deg":0,"beta2_deg":0,"L":0})j");
  for (double r : radii(3)) EXPECT_EQ(j.heightAt(r), Cutter::ball(6).heightAt(r));
}

TEST(CutterParse, BadStringsNameTheSpec) {
  const std::vector<std::string> bad = {"ball:-1",
                                        "bull:6:4",
                                        "vee:6:0",
                                        "vee:6:180",
                                        "flat:",
                                        "flat:abc",
                                        "sphere:6",
                                        "ball:6:@1",
                                        "ball:nan",
                                        "ball:inf",
                                        "ball:6:7",
                                        "bull:6",
                                        "taper:6:6:10",
                                        "taper:6:1",
                                        "drill:5:0",
                                        "ball",
                                        "",
                                        "ball:6:@",
                                        "ball:6:@x",
                                        "flat:10mm",
                                        "{\"R1\":1,",
                                        "{\"R1\":\"a\"}",
                                        "{\"R3\":1}",
                                        "[1,2]",
                                        "{\"R1\":1,\"R2\":1,\"beta1_deg\":60,\"beta2_deg\":60}",
                                        "{\"R1\":1,\"flute_length\":5}@6",
                                        "ball:0"};
  for (const std::string& s : bad) {
    try {
      Cutter::parse(s);
      ADD_FAILURE() << "accepted '" << s << "'";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("tool '" + s + "'"), std::string::npos) << e.what();
    }
  }
  try {
    Cutter::parse("bull:6:4");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "tool 'bull:6:4': corner radius 4 exceeds D/2 = 3");
  }
  try {
    Cutter::parse("sphere:6");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown tool kind 'sphere'"), std::string::npos);
  }
  try {
    Cutter::parse("ball:6:@1");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("shorter than the cutting profile (3 mm high)"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace voxcam
