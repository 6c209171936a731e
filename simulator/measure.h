#pragma once
// Measurement of a cut stock against the part (issue 6): gouge, residual, scallop and uncut
// material from area-uniform samples of the part surface, each measured along its outward normal.
//
// Why it is exact and not a voxel reading: the voxel field (Stock) only says roughly where the cut
// surface is (a trilinear reading is off by up to half a voxel times the surface slope at a crease)
// and which moves cut there (attribution). The value itself comes from the tool geometry: material
// at q = inside the blank (exact box / cylinder SDF, CGAL for mesh blanks) and outside the swept
// tool body of every move attributed to the voxels around the surface crossing. The swept distances
// are the simulator's own exact element math (removal_impl.h), regenerated per move with a ten
// times finer chord / rotary sub-step budget than the simulation used; the crossing along p + t·n
// is root-found (Illinois) to 1e-9 mm. So a scallop ridge or a dimple between grid nodes is
// measured at its true height, and peaks between samples are found by a pattern search around the
// worst samples.
//
// Error bound (uncertainty()): (rampVoxels/256 + 0.05·f + 1e-4) voxel, 0.0207 voxel at the default
// ramp of 4 voxels and pose budget f = 0.1. The voxel-dependent term is the attribution: a move
// that never lowered a voxel byte near the surface (it stayed within one byte, w/128, of an earlier
// move) is not a candidate there. The moves are regenerated with f = 0.1 of the simulation's pose
// budget (rotary sub-steps 0.05·f voxel, arc chords less; f grows to 0.3 or 1 when that would take
// more than 4M primitives, and the bound with it); the swept-distance search takes 1e-4 voxel.
// tests/simulator/measure_accuracy_test.cpp checks the bound on analytic cases.
//
// Sign convention: deviation > 0 residual stock above the part surface, < 0 gouge (reported as a
// positive depth). Units mm.
//
// Bounds on the along-normal reading T: a gouge is no deeper than the deepest removed point on
// the ray lies inside the part; a residual is min(T, max(tCell, dAir)): no longer than the ray
// stays in the sample's own Voronoi cell of the part (nearer to p than to any other part of the
// surface), never less than the distance to the nearest air (a fan of tilted rays). Over flat and
// convex surfaces tCell = T (readings unchanged); it acts only in concave corners, where the
// normal can run along a band of stock left on the adjacent wall.
//
// Uncut: residual beyond scallopLimit in a region no pass reached, or where the tool cannot touch
// the part (a ball's / bull's corner torus does not fit, a flat's side cannot reach a steep wall
// in a corner); where a later tool cut after the move that formed the surface (a roughing
// allowance), the later tools are the ones asked.
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include "core/cutter.h"
#include "core/math.h"
#include "core/memory.h"
#include "core/mesh.h"
#include "core/parallel.h"
#include "gcode/move.h"
#include "simulator/stock.h"

namespace voxcam {
struct BlankSpec;
}

namespace voxcam::simulator {

// Signed distance of the blank (mm, < 0 inside, 1-Lipschitz).
using SdfFn = std::function<double(const Vec3d&)>;
// Exact SDF of a BLANK: box and cylinder analytic, a mesh through the CGAL MeshQuery (loaded here;
// throws InputError for a bad mesh).
SdfFn blankSdf(const BlankSpec& blank);

struct MeasureOptions {
  double spacing = 0;             // mm between surface samples; 0: one sample per voxel² of area
  size_t maxSamples = 8'000'000;  // the spacing grows to stay under this
  uint64_t seed = 1;              // deterministic sample placement
  double scallopLimit = 0.02;     // mm: residual beyond this where no pass reached is "uncut"
  int refinePeaks = 32;           // scallop peaks refined by the pattern search
  int refineGouges = 32;          // gouge regions refined (deepest first)
  int confirmWorst = 3;           // gouge regions confirmed by the voxel-free exact check
  double gougeTolerance = -1;     // mm; a sample gouges below −this (default 0.001 voxel)
  size_t maxPrimitives = 4'000'000;  // regenerated primitives (80 B each) before the pose budget
                                     // coarsens (uncertainty() grows)
  bool progress = false;
  // Where the per-sample evaluation runs (measure_impl.h, the same function on both): Auto takes
  // CUDA when built and a device is present. The CUDA path needs an analytic blank (box or
  // cylinder; a mesh blank is measured on the CPU) and leaves the mesh corrections, refinement
  // and statistics to the host. Cuda without a device throws UsageError.
  Backend backend = Backend::Auto;
};

// Per-sample flags.
constexpr uint8_t kSampleTouched = 1;  // the cut surface there is a tool surface (not the blank)
constexpr uint8_t kSampleUncut = 2;    // residual > scallopLimit that no pass reached
constexpr uint8_t kSampleInexact = 4;  // no exact crossing found; the voxel estimate is used

struct SurfaceSample {
  Vec3d p = Vec3d::Zero();  // on the part surface (mm)
  Vec3d n = Vec3d::Zero();  // outward unit normal (the triangle's)
  double weight = 0;        // area it stands for (mm²); the weights sum to the part's area
  uint32_t tri = 0;
  double deviation = 0;     // mm, > 0 residual, < 0 gouge
  uint32_t move = kNoMove;  // the move that cut the surface there (earliest reaching it)
  uint8_t flags = 0;
};

// The samples of a measurement: 1M of them are 80 MB, so the vector leaves them unconstructed
// and the sampler constructs each in place, in parallel (NoInitAllocator).
static_assert(std::is_aggregate_v<SurfaceSample> &&
              std::is_trivially_destructible_v<SurfaceSample>);
using SampleVector = std::vector<SurfaceSample, NoInitAllocator<SurfaceSample>>;

struct PointDeviation {
  double deviation = 0;
  uint32_t move = kNoMove;
  bool touched = false;
  bool exact = true;
};

struct DeviationStats {
  double max = 0, mean = 0, p95 = 0;  // area weighted
};

struct GougeRegion {
  double depth = 0;  // mm, positive (refined)
  Vec3d at = Vec3d::Zero();
  Vec3d normal = Vec3d::Zero();
  double area = 0;              // mm²
  double volume = 0;            // mm³: Σ sample area × depth
  std::vector<int> lines;       // source lines of the moves that cut it, deepest first
  std::vector<uint32_t> moves;  // the same as move indices
  double exactDepth = -1;       // the voxel-free check (-1: not run)
  bool confirmed = false;       // |exactDepth − depth| ≤ uncertainty
  size_t samples = 0;
};

struct Measurement {
  SampleVector samples;
  double spacing = 0;
  double uncertainty = 0;  // mm
  double partArea = 0;
  // Gouge (depths positive).
  double gougeMax = 0, gougeVolume = 0;
  // Worst first; only the regions deeper than max(gougeTolerance, uncertainty) (shallower ones
  // are within the measurement error; gougeMax and gougeVolume still include them).
  std::vector<GougeRegion> gouges;
  // Regions among the confirmed worst that the voxel-free check refuted (stock found exactly at
  // their deepest point): dropped, and not counted in gougeMax and gougeVolume.
  size_t refutedGouges = 0;
  // Residual on the whole part; scallop on finished samples (not uncut).
  DeviationStats residual;
  double residualVolume = 0;
  DeviationStats scallop;
  Vec3d residualPeakAt = Vec3d::Zero(), scallopPeakAt = Vec3d::Zero();
  double uncutArea = 0, uncutMax = 0;
  // Deviation histogram of the samples.
  double histMin = 0, histBin = 0;
  std::vector<uint64_t> histCounts;
  size_t refinedEvaluations = 0;
  size_t inexactSamples = 0;
  // Where the samples were evaluated and how long it took (s): the whole per-sample pass
  // (device evaluation + host corrections), the kernels alone, samples to and results from the
  // device; samples the device re-ran with large lists, and those it left to the host.
  Backend backend = Backend::Cpu;
  double evaluateSeconds = 0, kernelSeconds = 0, transferSeconds = 0;
  size_t deviceTier2Samples = 0, hostFallbackSamples = 0;
  // Wall time of each phase of run() (s), for the benchmark's breakdown: surface sampling (on
  // CUDA it also writes the device's pinned staging); the per-sample pass (evaluateSeconds,
  // = device + correct on CUDA; on the CPU it is followed by the first statistics pass, counted
  // in uncut); uncut classification with the passes over the samples that gather every sum,
  // list and the histogram; gouge regions with the refinement of their bottoms and of the
  // scallop peaks (in lockstep); the exact confirmation; the residual / scallop statistics with
  // the judgement of the refined peaks; the histogram (counted in the uncut pass, so ~0). On
  // CUDA, `device` is the device call (transfers, kernels, the residual pre-filter) and `correct`
  // the host's pass after it (CGAL corrections where needed, storing every sample, the first
  // statistics pass block by block); `hostCorrected` the samples the pre-filter left to the
  // host's residual check.
  struct Phases {
    double sample = 0, device = 0, correct = 0, uncut = 0, gouge = 0, confirm = 0, residual = 0,
           histogram = 0;
  } phases;
  size_t hostCorrected = 0;
};

class Measurer {
 public:
  // `tools` as Simulation takes them (one entry serves every tool number); `moves` the program as
  // simulated (Simulation::moves(), indices as in the stock's attribution). Keeps references to
  // stock, moves and part. Throws InputError for a part without area.
  Measurer(const Stock& stock, const gcode::MoveList& moves, const std::map<int, Cutter>& tools,
           SdfFn blank, const Mesh& part, const MeasureOptions& opts = {});
  ~Measurer();
  Measurer(const Measurer&) = delete;
  Measurer& operator=(const Measurer&) = delete;

  // Deviation at surface point p with outward unit normal n: voxel bracket, attributed moves,
  // exact crossing. Thread-safe.
  PointDeviation deviation(const Vec3d& p, const Vec3d& n) const;
  // The along-normal reading alone (before the gouge / residual corrections of deviation()), and
  // the same with the device's bounded lists (measure_impl.h: at most maxMoves gathered moves and
  // maxPrims kept primitives; *overflow set when they do not suffice, the result then void): the
  // CUDA kernel's list discipline run on the host, for tests. Thread-safe.
  PointDeviation alongNormal(const Vec3d& p, const Vec3d& n) const;
  PointDeviation alongNormalBounded(const Vec3d& p, const Vec3d& n, int maxMoves, int maxPrims,
                                    bool* overflow) const;
  // The voxel-free reference: every move of the program (no attribution, no voxel field) and the
  // blank, the first crossing from p along ±n within `range` mm found by a fine march then a root
  // search. Slow (one pass over all primitives); for checks and tests.
  PointDeviation exactDeviation(const Vec3d& p, const Vec3d& n, double range) const;
  // Area-uniform samples of the part surface (deterministic), deviations not yet measured.
  SampleVector sampleSurface(double* spacing = nullptr) const;
  // The whole measurement.
  Measurement run() const;
  double uncertainty() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace voxcam::simulator
