#include "tools/scene/scene_parts.h"

#include <algorithm>
#include <cmath>

#include "core/errors.h"
#include "planner/test_parts.h"

namespace voxcam::scene {

namespace {

double gauss(double x, double y, double cx, double cy, double s2) {
  return std::exp(-((x - cx) * (x - cx) + (y - cy) * (y - cy)) / s2);
}

// The freeform surface shared by freeform_mold and compound: two bumps, a dimple and a wave.
double freeform(double x, double y) {
  return 14 + 8 * gauss(x, y, 25, 30, 150) + 5 * gauss(x, y, 58, 24, 80) -
         3 * gauss(x, y, 52, 46, 60) + 1.2 * std::sin(x / 9.0) * std::cos(y / 11.0);
}

int cells(double len, double res) { return std::max(4, int(std::ceil(len / res))); }

}  // namespace

std::vector<std::string> generatedPartNames() {
  return {"hemisphere_plate", "freeform_mold", "compound", "pocket", "plate"};
}

Mesh generatePart(const std::string& name, double res) {
  if (!(res > 0)) throw InputError("part resolution must be > 0", name);
  if (name == "hemisphere_plate") {
    auto f = [](double x, double y) {
      const double r2 = (x - 30) * (x - 30) + (y - 30) * (y - 30);
      return 10 + std::sqrt(std::max(0.0, 400 - r2));
    };
    return planner::heightFieldMesh(f, 0, 60, 0, 60, cells(60, res), cells(60, res), 0);
  }
  if (name == "freeform_mold")
    return planner::heightFieldMesh(freeform, 0, 80, 0, 60, cells(80, res), cells(60, res), 0);
  if (name == "compound") {
    auto f = [](double x, double y) {
      // Intersection (min) with a cylinder about an axis parallel to X and a tilted plane; union
      // (max) with a sphere cap: every join is a crease the planner must not gouge.
      const double cyl = 6 + std::sqrt(std::max(0.0, 24.0 * 24.0 - (y - 30) * (y - 30)));
      const double plane = 24 - 0.12 * x;
      const double r2 = (x - 58) * (x - 58) + (y - 38) * (y - 38);
      const double sphere = r2 < 100 ? 12 + std::sqrt(100 - r2) : 0;
      return std::max(std::min({freeform(x, y), cyl, plane}), sphere);
    };
    return planner::heightFieldMesh(f, 0, 80, 0, 60, cells(80, res), cells(60, res), 0);
  }
  if (name == "pocket") return pocketBlockMesh(0, 0, 50, 40, 20, 10, 10, 40, 30, 8);
  if (name == "plate") return planner::boxMesh(Aabb{Vec3d(0, 0, 0), Vec3d(40, 30, 10)});
  throw InputError("unknown generated part '" + name + "'", "part.generate");
}

Mesh pocketBlockMesh(double x0, double y0, double x1, double y1, double h, double px0, double py0,
                     double px1, double py1, double depth) {
  if (!(x0 < px0 && px0 < px1 && px1 < x1 && y0 < py0 && py0 < py1 && py1 < y1 && depth > 0 &&
        depth < h))
    throw InputError("bad pocket block dimensions", "pocketBlockMesh");
  // A 3×3 grid of cells on x {x0,px0,px1,x1} × y {y0,py0,py1,y1}; the centre cell is the pocket.
  const double xs[4] = {x0, px0, px1, x1}, ys[4] = {y0, py0, py1, y1};
  const double zf = h - depth;
  Mesh m;
  auto v = [&](double x, double y, double z) {
    m.vertices.emplace_back(x, y, z);
    return int(m.vertices.size()) - 1;
  };
  int top[4][4], bot[4][4], floor[4][4] = {};
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i) {
      top[j][i] = v(xs[i], ys[j], h);
      bot[j][i] = v(xs[i], ys[j], 0);
    }
  for (int j = 1; j < 3; ++j)
    for (int i = 1; i < 3; ++i) floor[j][i] = v(xs[i], ys[j], zf);
  auto quad = [&](int a, int b, int c, int d) {  // counter-clockwise seen from outside
    m.triangles.emplace_back(a, b, c);
    m.triangles.emplace_back(a, c, d);
  };
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) {
      quad(bot[j][i], bot[j + 1][i], bot[j + 1][i + 1], bot[j][i + 1]);  // bottom, −z
      if (i == 1 && j == 1)
        quad(floor[1][1], floor[1][2], floor[2][2], floor[2][1]);  // pocket floor, +z
      else
        quad(top[j][i], top[j][i + 1], top[j + 1][i + 1], top[j + 1][i]);  // top, +z
    }
  // Outer walls, 3 segments per side.
  for (int i = 0; i < 3; ++i) {
    quad(bot[0][i], bot[0][i + 1], top[0][i + 1], top[0][i]);          // y = y0, −y
    quad(bot[3][i + 1], bot[3][i], top[3][i], top[3][i + 1]);          // y = y1, +y
  }
  for (int j = 0; j < 3; ++j) {
    quad(bot[j + 1][0], bot[j][0], top[j][0], top[j + 1][0]);          // x = x0, −x
    quad(bot[j][3], bot[j + 1][3], top[j + 1][3], top[j][3]);          // x = x1, +x
  }
  // Pocket walls face into the pocket.
  quad(floor[1][2], floor[1][1], top[1][1], top[1][2]);  // y = py0, normal +y
  quad(floor[2][1], floor[2][2], top[2][2], top[2][1]);  // y = py1, normal −y
  quad(floor[1][1], floor[2][1], top[2][1], top[1][1]);  // x = px0, normal +x
  quad(floor[2][2], floor[1][2], top[1][2], top[2][2]);  // x = px1, normal −x
  return m;
}

}  // namespace voxcam::scene
