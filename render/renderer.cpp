#include "render/renderer.h"

#define GL_GLEXT_PROTOTYPES 1
#include <GL/gl.h>
#include <GL/glext.h>
#include <GL/osmesa.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "core/parallel.h"

namespace voxcam::render {

namespace {

Aabb boundsOf(const std::vector<float>& xyz) {
  Aabb b;
  for (size_t i = 0; i + 2 < xyz.size(); i += 3) b.extend(Vec3d(xyz[i], xyz[i + 1], xyz[i + 2]));
  return b;
}

// Per-pixel Phong with a key and a fill light fixed to the camera (so every view is lit alike),
// two-sided so open or inverted pieces still shade. GLSL 1.20 keeps the fixed-function inputs.
const char* kVertexShader = R"(#version 120
varying vec3 vN;
varying vec4 vC;
void main() {
  vN = gl_NormalMatrix * gl_Normal;
  vC = gl_Color;
  gl_Position = gl_ModelViewProjectionMatrix * gl_Vertex;
}
)";

const char* kFragmentShader = R"(#version 120
uniform int lit;
varying vec3 vN;
varying vec4 vC;
void main() {
  if (lit == 0) { gl_FragColor = vC; return; }
  vec3 n = normalize(vN);
  if (!gl_FrontFacing) n = -n;
  vec3 l1 = normalize(vec3(-0.35, 0.55, 1.0));
  vec3 l2 = normalize(vec3(0.7, -0.4, 0.5));
  float d1 = max(dot(n, l1), 0.0);
  float d2 = max(dot(n, l2), 0.0);
  vec3 h = normalize(l1 + vec3(0.0, 0.0, 1.0));
  float s = pow(max(dot(n, h), 0.0), 48.0);
  vec3 c = vC.rgb * (0.30 + 0.60 * d1 + 0.20 * d2) + vec3(0.22 * s);
  gl_FragColor = vec4(min(c, vec3(1.0)), vC.a);
}
)";

GLuint compileShader(GLenum type, const char* src) {
  GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &src, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[1024] = {0};
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    glDeleteShader(s);
    throw ResourceError(std::string("OpenGL shader does not compile: ") + log, "OSMesa");
  }
  return s;
}

}  // namespace

Aabb RenderMesh::bounds() const { return boundsOf(positions); }
Aabb RenderLines::bounds() const { return boundsOf(positions); }
Aabb Scene::bounds() const {
  Aabb b;
  for (const auto& m : meshes) b.extend(m.bounds());
  for (const auto* m : meshRefs) b.extend(m->bounds());
  for (const auto& l : lines) b.extend(l.bounds());
  return b;
}

ViewSpec parseView(const std::string& s) {
  if (s == "iso") return {s, 45, 35.264};
  if (s == "top") return {s, 0, 90};
  if (s == "front") return {s, 0, 0};
  if (s == "right") return {s, 90, 0};
  if (s == "back") return {s, 180, 0};
  if (s == "left") return {s, -90, 0};
  if (s == "bottom") return {s, 0, -90};
  const auto comma = s.find_first_of(",:");
  if (comma != std::string::npos) {
    try {
      size_t n1 = 0, n2 = 0;
      const std::string a = s.substr(0, comma), e = s.substr(comma + 1);
      const double az = std::stod(a, &n1), el = std::stod(e, &n2);
      if (n1 == a.size() && n2 == e.size() && std::isfinite(az) && el >= -90 && el <= 90) {
        char name[64];
        std::snprintf(name, sizeof name, "view_%g_%g", az, el);
        return {name, az, el};
      }
    } catch (const std::exception&) {
    }
  }
  throw UsageError(
      "bad view '" + s +
          "': expected iso, top, front, right, left, back, bottom "
          "or AZIMUTH,ELEVATION (or AZIMUTH:ELEVATION) in degrees, elevation in -90..90",
      "--view");
}

cv::Point2d Camera::project(const Vec3d& p, int w, int h) const {
  const Vec3d d = p - center;
  const double u = right.dot(d), v = up.dot(d);
  return {(u / halfWidth + 1) * 0.5 * w, (1 - v / halfHeight) * 0.5 * h};
}

namespace {

void viewBasis(const ViewSpec& view, Vec3d& eye, Vec3d& right, Vec3d& up) {
  const double az = degToRad(view.azimuthDeg), el = degToRad(view.elevationDeg);
  eye = Vec3d(std::sin(az) * std::cos(el), -std::cos(az) * std::cos(el), std::sin(el));
  right = Vec3d(std::cos(az), std::sin(az), 0);
  up = right.cross(-eye).normalized();
}

}  // namespace

Camera frameView(const ViewSpec& view, const Aabb& boundsIn, double aspect,
                 const std::array<double, 4>& fit, double margin) {
  Aabb bounds = boundsIn;
  if (bounds.empty()) bounds = Aabb{Vec3d(-1, -1, -1), Vec3d(1, 1, 1)};
  Camera c;
  viewBasis(view, c.eyeDir, c.right, c.up);
  double umin = kInf, umax = -kInf, vmin = kInf, vmax = -kInf;
  for (int k = 0; k < 8; ++k) {
    const Vec3d p((k & 1) ? bounds.max.x() : bounds.min.x(),
                  (k & 2) ? bounds.max.y() : bounds.min.y(),
                  (k & 4) ? bounds.max.z() : bounds.min.z());
    umin = std::min(umin, c.right.dot(p)), umax = std::max(umax, c.right.dot(p));
    vmin = std::min(vmin, c.up.dot(p)), vmax = std::max(vmax, c.up.dot(p));
  }
  const double du = std::max(umax - umin, 1e-6), dv = std::max(vmax - vmin, 1e-6);
  const double fw = std::max(fit[2] - fit[0] - 2 * margin, 0.05);
  const double fh = std::max(fit[3] - fit[1] - 2 * margin, 0.05);
  c.halfHeight = std::max(dv / (2 * fh), du / (2 * fw * aspect));
  c.halfWidth = c.halfHeight * aspect;
  const double cx = 0.5 * (fit[0] + fit[2]), cy = 0.5 * (fit[1] + fit[3]);
  const double ucam = 0.5 * (umin + umax) + c.halfWidth * (1 - 2 * cx);
  const double vcam = 0.5 * (vmin + vmax) - c.halfHeight * (1 - 2 * cy);
  c.center = ucam * c.right + vcam * c.up + c.eyeDir.dot(bounds.center()) * c.eyeDir;
  return c;
}

Camera closeUpCamera(const Vec3d& target, const Vec3d& eyeDirIn, double halfSize, double aspect) {
  Camera c;
  c.eyeDir = eyeDirIn.normalized();
  // Keep +Z up on the screen where possible (the machine's up), else +Y.
  Vec3d ref = std::abs(c.eyeDir.z()) < 0.95 ? Vec3d(0, 0, 1) : Vec3d(0, 1, 0);
  c.right = ref.cross(c.eyeDir).normalized();
  c.up = c.eyeDir.cross(c.right).normalized();
  c.center = target;
  c.halfHeight = aspect >= 1 ? halfSize : halfSize / aspect;
  c.halfWidth = c.halfHeight * aspect;
  c.nearDistance = 6 * halfSize;
  return c;
}

std::pair<int, int> parseSize(const std::string& s) {
  const auto x = s.find_first_of("xX");
  try {
    if (x != std::string::npos) {
      size_t n1 = 0, n2 = 0;
      const std::string a = s.substr(0, x), b = s.substr(x + 1);
      const int w = std::stoi(a, &n1), h = std::stoi(b, &n2);
      if (n1 == a.size() && n2 == b.size() && w >= 16 && h >= 16 && w <= 8192 && h <= 8192)
        return {w, h};
    }
  } catch (const std::exception&) {
  }
  throw UsageError("bad image size '" + s + "': expected WxH, 16..8192 pixels each, e.g. 1280x960",
                   "--size");
}

RenderMesh clusterVertices(const RenderMesh& m, const Camera& cam, double cell) {
  const size_t nv = m.vertexCount();
  std::vector<uint64_t> key(nv);
  const double inv = 1.0 / cell;
  constexpr int64_t kOff = int64_t(1) << 20;
  parallelFor(int64_t(nv), [&](int64_t i) {
    const Vec3d p(m.positions[3 * i], m.positions[3 * i + 1], m.positions[3 * i + 2]);
    const Vec3d d = p - cam.center;
    const auto q = [&](const Vec3d& axis) {
      return uint64_t(
          std::clamp<int64_t>(int64_t(std::floor(axis.dot(d) * inv)) + kOff, 0, 2 * kOff - 1));
    };
    key[size_t(i)] = q(cam.right) | (q(cam.up) << 21) | (q(cam.eyeDir) << 42);
  });
  // Open addressing: cluster ids in order of first vertex.
  size_t cap = 1;
  while (cap < 2 * nv) cap <<= 1;
  std::vector<uint64_t> slotKey(cap, ~uint64_t(0));
  std::vector<uint32_t> slotId(cap, 0);
  std::vector<uint32_t> cluster(nv);
  uint32_t nc = 0;
  for (size_t i = 0; i < nv; ++i) {
    const uint64_t k = key[i];
    size_t h = size_t((k * 0x9E3779B97F4A7C15ull) >> 20) & (cap - 1);
    while (slotKey[h] != k && slotKey[h] != ~uint64_t(0)) h = (h + 1) & (cap - 1);
    if (slotKey[h] == ~uint64_t(0)) slotKey[h] = k, slotId[h] = nc++;
    cluster[i] = slotId[h];
  }
  const bool hasN = m.normals.size() == m.positions.size();
  const bool hasC = m.colors.size() == nv * 4;
  std::vector<double> pos(size_t(nc) * 3, 0.0), nor(hasN ? size_t(nc) * 3 : 0, 0.0);
  std::vector<uint32_t> col(hasC ? size_t(nc) * 4 : 0, 0), cnt(nc, 0);
  for (size_t i = 0; i < nv; ++i) {
    const uint32_t c = cluster[i];
    ++cnt[c];
    for (int k = 0; k < 3; ++k) pos[3 * c + k] += m.positions[3 * i + k];
    if (hasN)
      for (int k = 0; k < 3; ++k) nor[3 * c + k] += m.normals[3 * i + k];
    if (hasC)
      for (int k = 0; k < 4; ++k) col[4 * c + k] += m.colors[4 * i + k];
  }
  RenderMesh out;
  out.color = m.color;
  out.ghost = m.ghost;
  out.positions.resize(size_t(nc) * 3);
  if (hasN) out.normals.resize(size_t(nc) * 3);
  if (hasC) out.colors.resize(size_t(nc) * 4);
  for (uint32_t c = 0; c < nc; ++c) {
    for (int k = 0; k < 3; ++k) out.positions[3 * c + k] = float(pos[3 * c + k] / cnt[c]);
    if (hasN) {
      const Vec3d n(nor[3 * c], nor[3 * c + 1], nor[3 * c + 2]);
      const Vec3d u = n.norm() > 1e-12 ? Vec3d(n.normalized()) : Vec3d(0, 0, 1);
      for (int k = 0; k < 3; ++k) out.normals[3 * c + k] = float(u[k]);
    }
    if (hasC)
      for (int k = 0; k < 4; ++k)
        out.colors[4 * c + k] = uint8_t((col[4 * c + k] + cnt[c] / 2) / cnt[c]);
  }
  out.indices.reserve(m.indices.size() / 2);
  for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
    const uint32_t a = cluster[m.indices[t]], b = cluster[m.indices[t + 1]],
                   c = cluster[m.indices[t + 2]];
    if (a != b && b != c && a != c) out.indices.insert(out.indices.end(), {a, b, c});
  }
  return out;
}

struct Renderer::Impl {
  OSMesaContext ctx = nullptr;
  std::vector<uint8_t> buffer;
  GLuint program = 0;
  GLint litLoc = -1;
  int maxWidth = 4096, maxHeight = 4096;
};

Renderer::Renderer() : impl_(std::make_unique<Impl>()) {
  // Prefer llvmpipe (JIT, multi-threaded) over softpipe; a user's own choice wins.
  static std::once_flag envOnce;
  std::call_once(envOnce, [] { setenv("GALLIUM_DRIVER", "llvmpipe", 0); });
  const int attribs[] = {OSMESA_FORMAT,
                         OSMESA_RGBA,
                         OSMESA_DEPTH_BITS,
                         24,
                         OSMESA_STENCIL_BITS,
                         0,
                         OSMESA_ACCUM_BITS,
                         0,
                         OSMESA_PROFILE,
                         OSMESA_COMPAT_PROFILE,
                         OSMESA_CONTEXT_MAJOR_VERSION,
                         2,
                         OSMESA_CONTEXT_MINOR_VERSION,
                         1,
                         0};
  impl_->ctx = OSMesaCreateContextAttribs(attribs, nullptr);
  if (!impl_->ctx) impl_->ctx = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, nullptr);
  if (!impl_->ctx)
    throw ResourceError(
        "cannot create an OSMesa off-screen OpenGL context (is libOSMesa "
        "installed and GALLIUM_DRIVER a valid driver?)",
        "OSMesa");
  // A context is only usable once bound to a buffer: bind a small one to compile the shaders.
  impl_->buffer.assign(16 * 16 * 4, 0);
  if (!OSMesaMakeCurrent(impl_->ctx, impl_->buffer.data(), GL_UNSIGNED_BYTE, 16, 16)) {
    OSMesaDestroyContext(impl_->ctx);
    throw ResourceError("cannot bind the OSMesa context to a buffer", "OSMesa");
  }
  GLint mw = 0, mh = 0;
  OSMesaGetIntegerv(OSMESA_MAX_WIDTH, &mw);
  OSMesaGetIntegerv(OSMESA_MAX_HEIGHT, &mh);
  if (mw > 0) impl_->maxWidth = mw;
  if (mh > 0) impl_->maxHeight = mh;
  try {
    const GLuint vs = compileShader(GL_VERTEX_SHADER, kVertexShader);
    const GLuint fs = compileShader(GL_FRAGMENT_SHADER, kFragmentShader);
    impl_->program = glCreateProgram();
    glAttachShader(impl_->program, vs);
    glAttachShader(impl_->program, fs);
    glLinkProgram(impl_->program);
    glDeleteShader(vs);
    glDeleteShader(fs);
    GLint ok = 0;
    glGetProgramiv(impl_->program, GL_LINK_STATUS, &ok);
    if (!ok) throw ResourceError("OpenGL shader program does not link", "OSMesa");
    impl_->litLoc = glGetUniformLocation(impl_->program, "lit");
  } catch (...) {
    OSMesaDestroyContext(impl_->ctx);
    throw;
  }
}

Renderer::~Renderer() {
  if (impl_ && impl_->ctx) OSMesaDestroyContext(impl_->ctx);
}

std::string Renderer::glRenderer() const {
  OSMesaMakeCurrent(impl_->ctx, impl_->buffer.data(), GL_UNSIGNED_BYTE, 16, 16);
  const auto* s = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  return s ? s : "unknown";
}

cv::Mat Renderer::render(const Scene& scene, const Camera& cam, const RenderOptions& opts) {
  if (opts.width < 1 || opts.height < 1 || opts.width > 8192 || opts.height > 8192)
    throw UsageError("image size " + std::to_string(opts.width) + "x" +
                         std::to_string(opts.height) + " outside 1..8192",
                     "render");
  int ss = std::max(1, opts.supersample);
  while (ss > 1 && (opts.width * ss > impl_->maxWidth || opts.height * ss > impl_->maxHeight)) --ss;
  const int w = opts.width * ss, h = opts.height * ss;
  if (w > impl_->maxWidth || h > impl_->maxHeight)
    throw ResourceError(
        "image " + std::to_string(w) + "x" + std::to_string(h) + " exceeds the OSMesa limit",
        "OSMesa");
  impl_->buffer.assign(size_t(w) * h * 4, 0);
  if (!OSMesaMakeCurrent(impl_->ctx, impl_->buffer.data(), GL_UNSIGNED_BYTE, w, h))
    throw ResourceError(
        "OSMesa refused a " + std::to_string(w) + "x" + std::to_string(h) + " buffer", "OSMesa");
  glViewport(0, 0, w, h);
  glClearColor(float(opts.background[2] / 255.0), float(opts.background[1] / 255.0),
               float(opts.background[0] / 255.0), 1.0f);
  glClearDepth(1.0);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);

  // Depth range: the scene's extent along the view direction, clipped at nearDistance.
  const Aabb sb = scene.bounds();
  double zmin = -1, zmax = 1;
  if (!sb.empty()) {
    zmin = kInf, zmax = -kInf;
    for (int k = 0; k < 8; ++k) {
      const Vec3d p((k & 1) ? sb.max.x() : sb.min.x(), (k & 2) ? sb.max.y() : sb.min.y(),
                    (k & 4) ? sb.max.z() : sb.min.z());
      const double z = cam.eyeDir.dot(p - cam.center);
      zmin = std::min(zmin, z), zmax = std::max(zmax, z);
    }
    const double pad = 0.01 * (zmax - zmin) + 1e-3;
    zmin -= pad, zmax += pad;
  }
  if (cam.nearDistance >= 0) zmax = std::min(zmax, cam.nearDistance);
  if (zmax <= zmin) zmax = zmin + 1;

  glMatrixMode(GL_PROJECTION);
  glLoadIdentity();
  glOrtho(-cam.halfWidth, cam.halfWidth, -cam.halfHeight, cam.halfHeight, -zmax, -zmin);
  glMatrixMode(GL_MODELVIEW);
  const Vec3d& r = cam.right;
  const Vec3d& u = cam.up;
  const Vec3d& e = cam.eyeDir;
  const GLdouble mv[16] = {r.x(),
                           u.x(),
                           e.x(),
                           0,
                           r.y(),
                           u.y(),
                           e.y(),
                           0,
                           r.z(),
                           u.z(),
                           e.z(),
                           0,
                           -r.dot(cam.center),
                           -u.dot(cam.center),
                           -e.dot(cam.center),
                           1};
  glLoadMatrixd(mv);

  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LEQUAL);
  glDisable(GL_CULL_FACE);
  glUseProgram(impl_->program);

  std::vector<GLuint> buffers;
  auto upload = [&](GLenum target, const void* data, size_t bytes) {
    GLuint b = 0;
    glGenBuffers(1, &b);
    glBindBuffer(target, b);
    glBufferData(target, GLsizeiptr(bytes), data, GL_STATIC_DRAW);
    buffers.push_back(b);
    return b;
  };
  const double pixelMm = 2 * cam.halfWidth / opts.width;
  auto drawMesh = [&](const RenderMesh& full) {
    if (full.indices.empty()) return;
    RenderMesh reduced;
    const bool decimate =
        opts.decimateAbove > 0 && opts.clusterPixels > 0 &&
        double(full.triangleCount()) > opts.decimateAbove * double(opts.width) * opts.height;
    if (decimate) reduced = clusterVertices(full, cam, opts.clusterPixels * pixelMm);
    const RenderMesh& m = decimate ? reduced : full;
    if (m.closed && !m.ghost) {
      glEnable(GL_CULL_FACE);
      glCullFace(GL_BACK);
      glFrontFace(GL_CCW);
    } else {
      glDisable(GL_CULL_FACE);
    }
    glUniform1i(impl_->litLoc, 1);
    glEnableClientState(GL_VERTEX_ARRAY);
    upload(GL_ARRAY_BUFFER, m.positions.data(), m.positions.size() * sizeof(float));
    glVertexPointer(3, GL_FLOAT, 0, nullptr);
    const bool hasNormals = m.normals.size() == m.positions.size();
    if (hasNormals) {
      glEnableClientState(GL_NORMAL_ARRAY);
      upload(GL_ARRAY_BUFFER, m.normals.data(), m.normals.size() * sizeof(float));
      glNormalPointer(GL_FLOAT, 0, nullptr);
    } else {
      glNormal3f(0, 0, 1);
    }
    const bool hasColors = m.colors.size() == m.vertexCount() * 4;
    if (hasColors) {
      glEnableClientState(GL_COLOR_ARRAY);
      upload(GL_ARRAY_BUFFER, m.colors.data(), m.colors.size());
      glColorPointer(4, GL_UNSIGNED_BYTE, 0, nullptr);
    } else {
      glColor4ub(m.color[0], m.color[1], m.color[2], m.color[3]);
    }
    upload(GL_ELEMENT_ARRAY_BUFFER, m.indices.data(), m.indices.size() * sizeof(uint32_t));
    glDrawElements(GL_TRIANGLES, GLsizei(m.indices.size()), GL_UNSIGNED_INT, nullptr);
    glBindBuffer(GL_ARRAY_BUFFER, 0);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, 0);
    glDisableClientState(GL_VERTEX_ARRAY);
    glDisableClientState(GL_NORMAL_ARRAY);
    glDisableClientState(GL_COLOR_ARRAY);
  };

  // Opaque meshes sit a hair behind the lines (depth range), so a path on a cut surface shows.
  glDepthRange(0.002, 1.0);
  glDisable(GL_BLEND);
  glDepthMask(GL_TRUE);
  for (const auto& m : scene.meshes)
    if (!m.ghost) drawMesh(m);
  for (const auto* m : scene.meshRefs)
    if (!m->ghost) drawMesh(*m);

  glDepthRange(0.0, 0.998);
  if (scene.linesOnTop) glDisable(GL_DEPTH_TEST);
  glUniform1i(impl_->litLoc, 0);
  for (const auto& l : scene.lines) {
    if (l.positions.size() < 6) continue;
    glLineWidth(std::max(1.0f, l.width * float(ss)));
    if (l.dashed) {
      glEnable(GL_LINE_STIPPLE);
      glLineStipple(std::max(1, 2 * ss), 0x0F0F);
    } else {
      glDisable(GL_LINE_STIPPLE);
    }
    glColor4ub(l.color[0], l.color[1], l.color[2], l.color[3]);
    glEnableClientState(GL_VERTEX_ARRAY);
    upload(GL_ARRAY_BUFFER, l.positions.data(), l.positions.size() * sizeof(float));
    glVertexPointer(3, GL_FLOAT, 0, nullptr);
    glDrawArrays(GL_LINES, 0, GLsizei(l.positions.size() / 3));
    glBindBuffer(GL_ARRAY_BUFFER, 0);
    glDisableClientState(GL_VERTEX_ARRAY);
  }
  glDisable(GL_LINE_STIPPLE);
  glEnable(GL_DEPTH_TEST);

  glDepthRange(0.002, 1.0);
  glEnable(GL_BLEND);
  glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
  glDepthMask(GL_FALSE);
  for (const auto& m : scene.meshes)
    if (m.ghost) drawMesh(m);
  for (const auto* m : scene.meshRefs)
    if (m->ghost) drawMesh(*m);
  glDepthMask(GL_TRUE);
  glDisable(GL_BLEND);

  glFinish();
  if (!buffers.empty()) glDeleteBuffers(GLsizei(buffers.size()), buffers.data());
  const GLenum err = glGetError();
  if (err == GL_OUT_OF_MEMORY)
    throw ResourceError("OpenGL out of memory while rendering", "OSMesa");

  cv::Mat rgba(h, w, CV_8UC4, impl_->buffer.data());
  cv::Mat bgr;
  cv::cvtColor(rgba, bgr, cv::COLOR_RGBA2BGR);
  cv::flip(bgr, bgr, 0);  // GL rows run bottom-up
  if (ss == 1) return bgr;
  cv::Mat out;
  cv::resize(bgr, out, cv::Size(opts.width, opts.height), 0, 0, cv::INTER_AREA);
  return out;
}

std::vector<uint8_t> encodePng(const cv::Mat& image) {
  std::vector<uint8_t> bytes;
  if (!cv::imencode(".png", image, bytes, {cv::IMWRITE_PNG_COMPRESSION, 6}))
    throw InternalError("PNG encoding failed", "render");
  return bytes;
}

void writePng(const cv::Mat& image, const std::string& path) {
  const std::vector<uint8_t> bytes = encodePng(image);
  writeFileAtomic(path, bytes.data(), bytes.size(), "PNG image");
}

}  // namespace voxcam::render
