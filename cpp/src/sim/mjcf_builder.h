// Small MJCF text builder for procedural catalog objects: primitives, inline convex meshes,
// rings of boxes (the walls of concave things such as mugs and bowls: MuJoCo convex-hulls every
// mesh, so a hollow object must be made of several convex parts). Numbers are printed with a
// fixed format so that the same seed always gives byte-identical MJCF text.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "rarbot/geometry.h"
#include "rarbot/random.h"

namespace rarbot::sim::mjcf {

// The project's deterministic generator (rarbot/random.h), by its old name here.
using rarbot::HashCombine;
using rarbot::Rng;

// Number formatting used in every attribute ("%.5f" trimmed of trailing zeros).
std::string Num(double v);
std::string Vec(const Vec3& v);
std::string Rgba(const Eigen::Vector4d& c);
// Text escaped for a double-quoted XML attribute (& < > " '), e.g. a user's file path.
std::string XmlAttribute(const std::string& text);
// MuJoCo quaternion "w x y z" of a rotation about z by yaw, then about the new y by pitch.
std::string QuatZY(double yaw, double pitch);
std::string QuatZ(double yaw);

// Colour from hue/saturation/value in [0, 1].
Eigen::Vector4d Hsv(double h, double s, double v, double a = 1.0);

// Accumulates <body> children and <asset> entries. Every name gets the builder's prefix
// ("object_" or "held_") so fragments never collide inside one scene.
class Builder {
 public:
  explicit Builder(std::string prefix) : prefix_(std::move(prefix)) {}

  // Materials: a textured one (MuJoCo builtin cube texture) or a flat colour. Returns the name.
  std::string TexturedMaterial(const std::string& builtin, const Eigen::Vector4d& rgb1,
                               const Eigen::Vector4d& rgb2, const std::string& mark, double random,
                               double shininess);
  std::string FlatMaterial(const Eigen::Vector4d& rgba, double shininess = 0.3);

  // Geoms (sizes are MuJoCo's: radii and half-lengths). extra: more attributes, verbatim.
  void Cylinder(const std::string& part, double radius, double half_height, const Vec3& pos,
                const std::string& material, const std::string& extra = "");
  void Box(const std::string& part, const Vec3& half, const Vec3& pos, const std::string& quat,
           const std::string& material, const std::string& extra = "");
  void Capsule(const std::string& part, double radius, const Vec3& from, const Vec3& to,
               const std::string& material, const std::string& extra = "");
  void Ellipsoid(const std::string& part, const Vec3& radii, const Vec3& pos,
                 const std::string& material, const std::string& extra = "");
  void Sphere(const std::string& part, double radius, const Vec3& pos, const std::string& material,
              const std::string& extra = "");
  // Convex mesh from inline vertices (MuJoCo computes the hull).
  void ConvexMesh(const std::string& part, const std::vector<Vec3>& vertices,
                  const std::string& material, const std::string& extra = "");
  // Truncated cone (frustum) from z0 (radius r0) to z1 (radius r1), as a convex mesh.
  void Frustum(const std::string& part, double r0, double r1, double z0, double z1,
               const std::string& material, int segments = 24, const std::string& extra = "");
  // A wall ring: n boxes of radial thickness `thick` whose inner faces lie on radius r_inner
  // at the bottom, from z0 to z0 + height, flared outwards by `flare` radians.
  void Ring(const std::string& part, double r_inner, double thick, double z0, double height,
            double flare, int n, const std::string& material, const std::string& extra = "");
  // Same, with the extra attributes of box i (at angle 2 pi i / n) given by extra_of(i).
  void Ring(const std::string& part, double r_inner, double thick, double z0, double height,
            double flare, int n, const std::string& material,
            const std::function<std::string(int)>& extra_of);
  void Site(const std::string& part, const Vec3& pos, double size = 0.005);
  // Verbatim body text (child bodies with joints, e.g. a hinged cap).
  void Raw(const std::string& text) { body_ += text; }
  void BeginBody(const std::string& part, const Vec3& pos);
  void EndBody() { body_ += "</body>\n"; }
  void Joint(const std::string& part, const std::string& attributes);

  const std::string& body() const { return body_; }
  const std::string& assets() const { return assets_; }
  std::string Name(const std::string& part) const { return prefix_ + part; }

 private:
  std::string prefix_;
  std::string body_;
  std::string assets_;
  int n_materials_ = 0;
  int n_meshes_ = 0;
};

}  // namespace rarbot::sim::mjcf
