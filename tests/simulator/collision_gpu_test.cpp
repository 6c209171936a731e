// The analytic collision cases of collision_test.cpp on the CUDA backend (suite CollisionCuda,
// label gpu, skipped without a device), and CPU–CUDA parity of the collision results on random
// moves of a holder tool near the stock: the same events, depths, places, clearances and needed
// stick-outs, bit for bit.
#define VOXCAM_COLLISION_TEST_CUDA 1
#include "collision_test.cpp"

namespace voxcam::simulator {
namespace {

Collisions randomRun(Backend backend, Stock& stock) {
  std::mt19937 rng(20);
  std::uniform_real_distribution<double> xy(5, 35), z(-12, 2);
  MoveList moves;
  Vec3d at(20, 20, 10);
  for (int i = 0; i < 300; ++i) {
    const Vec3d to(xy(rng), xy(rng), i % 3 == 0 ? 10.0 : z(rng));
    moves.push_back(mv(i % 3 == 0 ? MoveKind::Rapid : MoveKind::Feed, at, to, i + 1));
    at = to;
  }
  SimulationOptions so;
  so.backend = backend;
  so.progress = false;
  so.collisionHorizonMm = 4;
  so.fixtures.push_back(
      std::make_shared<const Stock>(Stock::fromBlank("box:-5,0,-10,3,40,8", 0.25)));
  Simulation sim(stock, {{1, Cutter::parse(R"({"type": "ball", "D": 6, "flute": 8, "stickout": 14,
                                       "neck": {"d": 5, "length": 11}, "holder": "ER16"})")}},
                 so);
  sim.run(moves);
  sim.finish();
  return sim.collisions();
}

TEST(CollisionParity, CpuAndCudaGiveTheSameEvents) {
  VOXCAM_SKIP_WITHOUT_CUDA();
  Stock a = Stock::box(box({0, 0, -15}, {40, 40, 0}), 0.25);
  Stock b = Stock::box(box({0, 0, -15}, {40, 40, 0}), 0.25);
  const Collisions cpu = randomRun(Backend::Cpu, a);
  const Collisions gpu = randomRun(Backend::Cuda, b);
  ASSERT_GT(cpu.count(), 0u);
  // Event by event, so a difference names the first one that differs.
  const auto ja = cpu.toJson(), jb = gpu.toJson();
  EXPECT_EQ(ja["by_class"].dump(), jb["by_class"].dump());
  ASSERT_EQ(ja["events"].size(), jb["events"].size());
  for (size_t i = 0; i < ja["events"].size(); ++i) {
    auto ea = ja["events"][i], eb = jb["events"][i];
    // A rapid's point is one voxel it cut (the removal's flag, removal.h): the backends may name
    // different ones of the same move; every other field, and every other class, is exact.
    if (ea.value("class", "") == "rapid") {
      ea.erase("at");
      eb.erase("at");
    }
    ASSERT_EQ(ea.dump(), eb.dump()) << "event " << i;
  }
  EXPECT_EQ(ja["min_clearance_mm"].dump(), jb["min_clearance_mm"].dump());
  EXPECT_EQ(ja["needed_stickout_mm"].dump(), jb["needed_stickout_mm"].dump());
  // The stock voxel by voxel (the backends' brick pools may order their slots differently).
  const Vec3i d = a.spec().dims;
  size_t differ = 0;
  for (int k = 0; k < d.z(); ++k)
    for (int j = 0; j < d.y(); ++j)
      for (int i = 0; i < d.x(); ++i) differ += a.get(i, j, k) != b.get(i, j, k);
  EXPECT_EQ(differ, 0u);
}

}  // namespace
}  // namespace voxcam::simulator
