#include "mjcf_builder.h"

#include <algorithm>
#include <cstdio>
#include <numbers>

namespace rarbot::sim::mjcf {

std::string Num(double v) {
  if (std::abs(v) < 5e-6) v = 0.0;  // never print "-0"
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%.5f", v);
  std::string s(buf);
  while (!s.empty() && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s;
}

std::string Vec(const Vec3& v) { return Num(v.x()) + " " + Num(v.y()) + " " + Num(v.z()); }

std::string Rgba(const Eigen::Vector4d& c) {
  return Num(c[0]) + " " + Num(c[1]) + " " + Num(c[2]) + " " + Num(c[3]);
}

std::string XmlAttribute(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char ch : text) {
    switch (ch) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out += ch;
    }
  }
  return out;
}

std::string QuatZY(double yaw, double pitch) {
  const Eigen::Quaterniond q =
      Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch, Vec3::UnitY());
  return Num(q.w()) + " " + Num(q.x()) + " " + Num(q.y()) + " " + Num(q.z());
}

std::string QuatZ(double yaw) { return QuatZY(yaw, 0.0); }

Eigen::Vector4d Hsv(double h, double s, double v, double a) {
  h = h - std::floor(h);
  const double c = v * s;
  const double hp = h * 6.0;
  const double x = c * (1 - std::abs(std::fmod(hp, 2.0) - 1));
  double r = 0, g = 0, b = 0;
  if (hp < 1) {
    r = c;
    g = x;
  } else if (hp < 2) {
    r = x;
    g = c;
  } else if (hp < 3) {
    g = c;
    b = x;
  } else if (hp < 4) {
    g = x;
    b = c;
  } else if (hp < 5) {
    r = x;
    b = c;
  } else {
    r = c;
    b = x;
  }
  const double m = v - c;
  return {r + m, g + m, b + m, a};
}

std::string Builder::TexturedMaterial(const std::string& builtin, const Eigen::Vector4d& rgb1,
                                      const Eigen::Vector4d& rgb2, const std::string& mark,
                                      double random, double shininess) {
  const std::string tex = Name("tex" + std::to_string(n_materials_));
  const std::string mat = Name("mat" + std::to_string(n_materials_));
  ++n_materials_;
  assets_ += "<texture name=\"" + tex + "\" type=\"cube\" builtin=\"" + builtin + "\" rgb1=\"" +
             Num(rgb1[0]) + " " + Num(rgb1[1]) + " " + Num(rgb1[2]) + "\" rgb2=\"" + Num(rgb2[0]) +
             " " + Num(rgb2[1]) + " " + Num(rgb2[2]) + "\" mark=\"" + mark + "\" markrgb=\"" +
             Num(rgb2[0] * 0.6) + " " + Num(rgb2[1] * 0.6) + " " + Num(rgb2[2] * 0.6) +
             "\" random=\"" + Num(random) + "\" width=\"64\" height=\"64\"/>\n";
  assets_ += "<material name=\"" + mat + "\" texture=\"" + tex +
             "\" texrepeat=\"2 2\" shininess=\"" + Num(shininess) + "\" specular=\"" +
             Num(0.2 + 0.5 * shininess) + "\"/>\n";
  return mat;
}

std::string Builder::FlatMaterial(const Eigen::Vector4d& rgba, double shininess) {
  const std::string mat = Name("mat" + std::to_string(n_materials_++));
  assets_ += "<material name=\"" + mat + "\" rgba=\"" + Rgba(rgba) + "\" shininess=\"" +
             Num(shininess) + "\" specular=\"" + Num(0.2 + 0.5 * shininess) + "\"/>\n";
  return mat;
}

namespace {
std::string Mat(const std::string& material) {
  return material.empty() ? std::string() : " material=\"" + material + "\"";
}
std::string Extra(const std::string& extra) { return extra.empty() ? std::string() : " " + extra; }
}  // namespace

void Builder::Cylinder(const std::string& part, double radius, double half_height, const Vec3& pos,
                       const std::string& material, const std::string& extra) {
  body_ += "<geom name=\"" + Name(part) + "\" type=\"cylinder\" size=\"" + Num(radius) + " " +
           Num(half_height) + "\" pos=\"" + Vec(pos) + "\"" + Mat(material) + Extra(extra) + "/>\n";
}

void Builder::Box(const std::string& part, const Vec3& half, const Vec3& pos,
                  const std::string& quat, const std::string& material, const std::string& extra) {
  body_ += "<geom name=\"" + Name(part) + "\" type=\"box\" size=\"" + Vec(half) + "\" pos=\"" +
           Vec(pos) + "\"" + (quat.empty() ? std::string() : " quat=\"" + quat + "\"") +
           Mat(material) + Extra(extra) + "/>\n";
}

void Builder::Capsule(const std::string& part, double radius, const Vec3& from, const Vec3& to,
                      const std::string& material, const std::string& extra) {
  body_ += "<geom name=\"" + Name(part) + "\" type=\"capsule\" size=\"" + Num(radius) +
           "\" fromto=\"" + Vec(from) + " " + Vec(to) + "\"" + Mat(material) + Extra(extra) +
           "/>\n";
}

void Builder::Ellipsoid(const std::string& part, const Vec3& radii, const Vec3& pos,
                        const std::string& material, const std::string& extra) {
  body_ += "<geom name=\"" + Name(part) + "\" type=\"ellipsoid\" size=\"" + Vec(radii) +
           "\" pos=\"" + Vec(pos) + "\"" + Mat(material) + Extra(extra) + "/>\n";
}

void Builder::Sphere(const std::string& part, double radius, const Vec3& pos,
                     const std::string& material, const std::string& extra) {
  body_ += "<geom name=\"" + Name(part) + "\" type=\"sphere\" size=\"" + Num(radius) + "\" pos=\"" +
           Vec(pos) + "\"" + Mat(material) + Extra(extra) + "/>\n";
}

void Builder::ConvexMesh(const std::string& part, const std::vector<Vec3>& vertices,
                         const std::string& material, const std::string& extra) {
  const std::string mesh = Name("mesh" + std::to_string(n_meshes_++));
  std::string verts;
  for (const Vec3& v : vertices) {
    if (!verts.empty()) verts.push_back(' ');
    verts.append(Vec(v));
  }
  assets_ += "<mesh name=\"" + mesh + "\" vertex=\"" + verts + "\"/>\n";
  body_ += "<geom name=\"" + Name(part) + "\" type=\"mesh\" mesh=\"" + mesh + "\"" + Mat(material) +
           Extra(extra) + "/>\n";
}

void Builder::Frustum(const std::string& part, double r0, double r1, double z0, double z1,
                      const std::string& material, int segments, const std::string& extra) {
  std::vector<Vec3> v;
  for (int i = 0; i < segments; ++i) {
    const double a = 2 * std::numbers::pi * i / segments;
    v.emplace_back(r0 * std::cos(a), r0 * std::sin(a), z0);
    v.emplace_back(r1 * std::cos(a), r1 * std::sin(a), z1);
  }
  ConvexMesh(part, v, material, extra);
}

void Builder::Ring(const std::string& part, double r_inner, double thick, double z0, double height,
                   double flare, int n, const std::string& material, const std::string& extra) {
  Ring(part, r_inner, thick, z0, height, flare, n, material, [&](int) { return extra; });
}

void Builder::Ring(const std::string& part, double r_inner, double thick, double z0, double height,
                   double flare, int n, const std::string& material,
                   const std::function<std::string(int)>& extra_of) {
  // Each box's tangential half-width covers its share of the mean circumference, with overlap
  // so the wall is closed for small spheres.
  const double slant = height / std::cos(flare);
  const double r_mid_bottom = r_inner + thick / 2;
  const double r_mid = r_mid_bottom + 0.5 * height * std::tan(flare);
  const double half_w = 1.08 * std::numbers::pi * (r_mid + thick / 2) / n;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * std::numbers::pi * i / n;
    const Vec3 pos(r_mid * std::cos(a), r_mid * std::sin(a), z0 + height / 2);
    Box(part + std::to_string(i), Vec3(thick / 2, half_w, slant / 2), pos, QuatZY(a, flare),
        material, extra_of(i));
  }
}

void Builder::Site(const std::string& part, const Vec3& pos, double size) {
  body_ += "<site name=\"" + Name(part) + "\" pos=\"" + Vec(pos) + "\" size=\"" + Num(size) +
           "\" rgba=\"0 0 0 0\"/>\n";
}

void Builder::BeginBody(const std::string& part, const Vec3& pos) {
  body_ += "<body name=\"" + Name(part) + "\" pos=\"" + Vec(pos) + "\">\n";
}

void Builder::Joint(const std::string& part, const std::string& attributes) {
  body_ += "<joint name=\"" + Name(part) + "\" " + attributes + "/>\n";
}

}  // namespace rarbot::sim::mjcf
