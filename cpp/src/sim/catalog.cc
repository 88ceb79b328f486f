// Procedural everyday objects for the simulated tabletop. Every object is built from MuJoCo
// primitives and inline convex meshes in its object frame (origin on the table under the base
// centre, z up). Concave objects (mugs, bowls, pans, cups with particles) are rings of boxes
// plus a bottom, because MuJoCo convex-hulls every mesh.
//
// Grasp conventions (world.h): the fingers close along the yaw frame's x axis, the pads span
// finger_length (0.05 m) below the end-effector origin, the palm sits above it. So a top-down
// grasp of an object-frame point at height z_tip puts the end-effector at z_tip + 0.05, and an
// object whose narrow side is its x axis is grasped with gripper yaw = object yaw.
//
// Task parameters each object carries (tasks.h reads them, demonstrator.h plans with them):
//   all:      "grasp_x", "grasp_y", "grasp_z" (object frame point between the fingertips),
//             "grasp_yaw" (gripper yaw relative to the object), "grasp_width" (m)
//   grasp:    "lift_height" (0.10), "hold_time" (2.0)
//   pour:     "rim_z", "opening_radius", "inner_radius_bottom", "particles", "particle_radius",
//             "pour_fraction" (0.6), "cup_height"
//   close_bottle: "neck_top_z", "neck_radius", "cap_inner_depth", "radial_clearance" (0.004)
//   insert_bread: "top_z", "slot_half_length", "slot_half_width", "insert_depth", "slice_height"
//   unscrew:  "cap_z", "unscrew_angle" (pi)
#include "rarbot/sim/catalog.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <regex>
#include <sstream>
#include <stdexcept>

#include "mjcf_builder.h"
#include "rarbot/sim/world.h"

namespace rarbot::sim {
namespace {

using mjcf::Builder;
using mjcf::Hsv;
using mjcf::Rng;
constexpr double kPi = std::numbers::pi;
constexpr double kFingerLength = 0.05;     // world.h GripperConfig::finger_length
constexpr double kBottleneckAbove = 0.15;  // b^O: end-effector this far above the grasp pose

// b^O for a target point of the object (EndEffectorWithCameraAbove, world.h): the end-effector
// placed so that the WRIST CAMERA, which sits beside the finger line
// (WorldConfig::wrist_camera_offset, 7 cm), is straight above the point. With the fingers above it
// instead, the object sat at the image edge at the bottleneck (7 cm off-axis 15-20 cm above it,
// against a 21 degree half field of view), and most near-bottleneck observations, the ones that
// decide alignment precision, saw it only in part. A human demonstrator would choose a bottleneck
// from which the object is in view. The demonstration then begins with a sideways move of the
// offset: the expert plans from the object's grasp parameters, not from b^O. A held object must
// stay out of the view (it hangs under the fingers, 7 cm off the camera's axis, a few cm below
// it; catalog_test.cc checks every one): it moves with the camera, so whatever of the object it
// hides is hidden in every observation.

struct ClassInfo {
  std::string name;
  std::string task;
  bool training;
  int rotational_symmetry;  // ObjectSpec::rotational_symmetry of every object of the class
};

const std::vector<ClassInfo>& Classes() {
  // Symmetry from the shapes below (from above, textures aside): cylinders and round vessels
  // are continuous (0); a box, a soap bar, a two-handled pot or bucket 2-fold, and the toaster
  // (its slots are; the lever and dial are a few pixels at the bottleneck, and a half-turned
  // slice goes into the slot as well); anything with one handle or spout none.
  // catalog_test.cc checks these against the wrist camera's depth images.
  static const std::vector<ClassInfo> k = {
      {"can", "grasp", true, 0},
      {"cup", "grasp", true, 0},
      {"box", "grasp", true, 2},
      {"teapot", "grasp", true, 1},
      {"mug", "pour", true, 1},
      {"bowl", "pour", true, 0},
      {"pan", "pour", true, 1},
      {"bottle", "close_bottle", true, 0},
      {"toaster", "insert_bread", true, 2},
      {"screwbottle", "unscrew", true, 0},
      {"banana", "grasp", false, 1},
      {"kettle", "grasp", false, 1},
      {"tin", "grasp", false, 0},
      {"jar", "grasp", false, 0},
      {"soap", "grasp", false, 2},
      {"flask", "grasp", false, 0},
      {"jug", "pour", false, 1},
      {"vase", "pour", false, 0},
      {"pot", "pour", false, 2},
      {"bucket", "pour", false, 2},
  };
  return k;
}

// How many intra-class test objects each training class gets (25 in all: the paper tests on
// 35 objects, 25 novel objects of the training classes and 10 of novel classes).
const std::map<std::string, int>& IntraCounts() {
  static const std::map<std::string, int> k = {
      {"can", 3},  {"cup", 3}, {"box", 3},    {"teapot", 2},  {"mug", 3},
      {"bowl", 3}, {"pan", 2}, {"bottle", 2}, {"toaster", 2}, {"screwbottle", 2}};
  return k;
}

const std::vector<std::string> kTasks = {"grasp", "pour", "close_bottle", "insert_bread",
                                         "unscrew"};
const std::vector<std::string> kSplits = {"train", "intra", "inter"};

// Random colour scheme of one object: a body colour and an accent colour.
struct Palette {
  Eigen::Vector4d main, accent;
};

Palette RandomPalette(Rng& rng) {
  const double h = rng.Uniform(0, 1);
  Palette p;
  p.main = Hsv(h, rng.Uniform(0.35, 0.9), rng.Uniform(0.45, 0.95));
  p.accent = Hsv(h + rng.Uniform(0.25, 0.75), rng.Uniform(0.2, 0.8), rng.Uniform(0.5, 1.0));
  return p;
}

// A textured body material: one of MuJoCo's builtin cube textures chosen at random.
std::string BodyMaterial(Builder& b, Rng& rng, const Palette& p) {
  static const char* kBuiltins[] = {"flat", "gradient", "checker"};
  static const char* kMarks[] = {"none", "random", "edge"};
  const std::string builtin = kBuiltins[rng.Int(0, 2)];
  const std::string mark = kMarks[rng.Int(0, 2)];
  return b.TexturedMaterial(builtin, p.main, builtin == "flat" ? p.main : p.accent, mark,
                            mark == "random" ? rng.Uniform(0.01, 0.08) : 0.0,
                            rng.Uniform(0.1, 0.8));
}

std::string Density(double rho) { return "density=\"" + mjcf::Num(rho) + "\""; }

void SetGrasp(ObjectSpec& s, double x, double y, double z_tip, double yaw, double width) {
  s.params["grasp_x"] = x;
  s.params["grasp_y"] = y;
  s.params["grasp_z"] = std::max(0.008, z_tip);
  s.params["grasp_yaw"] = yaw;
  s.params["grasp_width"] = width;
  s.bottleneck_in_object =
      EndEffectorWithCameraAbove(x, y, s.params["grasp_z"] + kFingerLength + kBottleneckAbove, yaw);
}

// The held cup of a pour, with its particles (top-level free spheres placed in the cup's frame).
void PourCup(ObjectSpec& s, Rng& rng) {
  Builder h("held_");
  const double r_in = rng.Uniform(0.026, 0.029), thick = 0.005, height = 0.07;
  const Palette p = RandomPalette(rng);
  const std::string m = h.FlatMaterial(p.main, 0.5);
  h.Cylinder("bottom", r_in + thick, 0.003, Vec3(0, 0, 0.003), m, Density(600));
  // The fingers close along the cup's x axis (held yaw 0), onto wall boxes 0 and 7. The other
  // boxes use collision bit 2 only (contype = conaffinity = 2; World::BuildMjcf gives every
  // default geom conaffinity 3 and the finger pads 1): they collide with everything except the
  // pads. A pad then touches the one box facing it (4 contacts) instead of also the corners of
  // its two neighbours (8): 24 fewer elliptic rows, ~20% of a pour scene's constraint rows.
  constexpr int kWallBoxes = 14;
  h.Ring("wall", r_in, thick, 0.0, height, 0.0, kWallBoxes, m, [&](int i) {
    const bool faces_a_finger = i == 0 || i == kWallBoxes / 2;
    return Density(600) + (faces_a_finger ? "" : " contype=\"2\" conaffinity=\"2\"");
  });
  s.held_body = h.body();
  s.mjcf_assets += h.assets();
  // Fingertips 3.5 cm below the rim: the cup's bottom is 8.5 cm below the end-effector origin.
  s.held_in_gripper = {0, 0, -(kFingerLength - 0.035) - height, 0};
  const int n = 20;
  const double pr = 0.0055;
  s.params["particles"] = n;
  s.params["particle_radius"] = pr;
  s.params["cup_height"] = height;
  s.params["cup_inner_radius"] = r_in;
  std::string w;
  const Eigen::Vector4d prgb = Hsv(rng.Uniform(0, 1), 0.8, 0.9);
  s.mjcf_assets +=
      "<material name=\"held_particle\" rgba=\"" + mjcf::Rgba(prgb) + "\" shininess=\"0.6\"/>\n";
  // The particles are a pourable medium: frictionless spheres (condim 1; priority 1 makes the
  // particle's condim and solref win in every contact it has) with stiff, critically damped
  // contacts (solref 0.005 1: 2.5 dt). Why each choice, measured on mug/bowl/pan pours:
  // - condim 3 (friction 0.3) costs 3 constraint rows and an elliptic cone per contact: the
  //   solver then ran 4-5x slower per step than with condim 1, for the same pour outcome.
  // - The former soft solref (0.02 1.5) let spheres falling ~10 cm sink through the 8 mm
  //   container bottom (5-12 mm penetration, stuck between it and the table); at 0.005 they
  //   rest on it (< 0.1 mm) and do not bounce out.
  // - Three slide joints (world x, y, z) instead of a free joint: a frictionless sphere gets no
  //   torque from contacts (normals pass through its centre) or gravity, so its rotation is
  //   dynamically inert; dropping the 3 rotational dofs per particle (nv 140 -> 80) changes
  //   no trajectory and roughly halves the solver's cost (dense matrices are nefc x nv).
  for (int i = 0; i < n; ++i) {
    // Three layers of seven (a centre and a ring of six), less one: 20 spheres.
    const int layer = i / 7, k = i % 7;
    const double rr = k == 0 ? 0.0 : 0.0165;
    const double a = 2 * kPi * k / 6 + 0.5 * layer;
    const Vec3 pos(rr * std::cos(a), rr * std::sin(a), 0.006 + pr + layer * (2 * pr + 0.002));
    const std::string id = "particle_" + std::to_string(i);
    w += "<body name=\"" + id + "\" pos=\"" + mjcf::Vec(pos) + "\">";
    for (const char* axis : {"x", "y", "z"})
      w += "<joint name=\"" + id + "_" + axis + "\" type=\"slide\" axis=\"" +
           (axis[0] == 'x'   ? "1 0 0"
            : axis[0] == 'y' ? "0 1 0"
                             : "0 0 1") +
           "\"/>";
    w += "<geom name=\"" + id + "\" type=\"sphere\" size=\"" + mjcf::Num(pr) +
         "\" material=\"held_particle\" density=\"1200\" condim=\"1\" priority=\"1\" "
         "solref=\"0.005 1\"/></body>\n";
  }
  s.mjcf_world = w;
}

// The pour bottleneck: the wrist camera this far above the container's rim. 30 cm puts a pan
// (up to 22 cm across with its handle) in view; a mug, 10-12 cm across with its handle, is
// brought closer so that the handle, the one cue to its turn, is not a few pixels of the
// alignment network's 64 px input. At 20 cm the held cup's bottom (8.5 cm below the
// end-effector) still clears the rim by 11.5 cm, and by 6.5 cm at the collection's lowest poses.
constexpr double kPourBottleneckAbove = 0.30;
constexpr double kMugPourBottleneckAbove = 0.20;

void SetPourTarget(ObjectSpec& s, double rim_z, double r_bottom, double r_open,
                   double bottleneck_above = kPourBottleneckAbove) {
  s.params["rim_z"] = rim_z;
  s.params["inner_radius_bottom"] = r_bottom;
  s.params["opening_radius"] = r_open;
  s.params["pour_fraction"] = 0.6;
  // The container is not grasped: the "grasp" point is where the cup's rim should be when the
  // pour starts (above the container centre); the bottleneck is above it.
  s.params["grasp_x"] = 0;
  s.params["grasp_y"] = 0;
  s.params["grasp_z"] = rim_z;
  s.params["grasp_yaw"] = 0;
  s.params["grasp_width"] = 0;
  s.bottleneck_in_object = EndEffectorWithCameraAbove(0, 0, rim_z + bottleneck_above, 0);
}

// ---------------- shape generators: one per class ----------------

void MakeCan(ObjectSpec& s, Rng& rng, Builder& b) {
  const double r = rng.Uniform(0.026, 0.036), h = rng.Uniform(0.09, 0.13);
  const Palette p = RandomPalette(rng);
  const std::string body = BodyMaterial(b, rng, p);
  const std::string metal = b.FlatMaterial({0.75, 0.76, 0.78, 1}, 0.9);
  b.Cylinder("body", r, h / 2 - 0.004, Vec3(0, 0, h / 2), body, Density(400));
  b.Cylinder("lid", r - 0.002, 0.004, Vec3(0, 0, h - 0.004), metal, Density(400));
  b.Cylinder("base", r - 0.002, 0.004, Vec3(0, 0, 0.004), metal, Density(400));
  SetGrasp(s, 0, 0, h - 0.04, 0, 2 * r);
}

void MakeCup(ObjectSpec& s, Rng& rng, Builder& b) {
  const double r0 = rng.Uniform(0.022, 0.027), r1 = rng.Uniform(0.031, 0.037),
               h = rng.Uniform(0.08, 0.11);
  const Palette p = RandomPalette(rng);
  b.Frustum("body", r0, r1, 0.0, h, BodyMaterial(b, rng, p), 24, Density(250));
  b.Cylinder("rim", r1 + 0.0015, 0.002, Vec3(0, 0, h - 0.002), b.FlatMaterial(p.accent),
             Density(250));
  const double z = h - 0.04;
  SetGrasp(s, 0, 0, z, 0, 2 * (r0 + (r1 - r0) * z / h));
}

void MakeBox(ObjectSpec& s, Rng& rng, Builder& b) {
  const double hx = rng.Uniform(0.02, 0.034), hy = rng.Uniform(0.035, 0.06),
               hz = rng.Uniform(0.03, 0.07);
  const Palette p = RandomPalette(rng);
  b.Box("body", Vec3(hx, hy, hz), Vec3(0, 0, hz), "", BodyMaterial(b, rng, p), Density(300));
  // A printed band around the box (visual only).
  b.Box("band", Vec3(hx + 0.0008, hy + 0.0008, hz * 0.2), Vec3(0, 0, hz * rng.Uniform(0.7, 1.3)),
        "", b.FlatMaterial(p.accent), "contype=\"0\" conaffinity=\"0\" mass=\"0.001\"");
  SetGrasp(s, 0, 0, 2 * hz - 0.04, 0, 2 * hx);
}

void MakeTeapot(ObjectSpec& s, Rng& rng, Builder& b) {
  const double rxy = rng.Uniform(0.034, 0.04), rz = rng.Uniform(0.034, 0.04);
  const double rx = rxy * rng.Uniform(1.0, 1.25);  // longer along the spout axis (y)
  const Palette p = RandomPalette(rng);
  const std::string body = BodyMaterial(b, rng, p), acc = b.FlatMaterial(p.accent, 0.6);
  // Fingers close along x: the spout and handle point along +-y, out of their way.
  b.Ellipsoid("body", Vec3(rxy, rx, rz), Vec3(0, 0, rz), body, Density(350));
  b.Cylinder("foot", 0.6 * rxy, 0.003, Vec3(0, 0, 0.003), acc, Density(350));  // stands flat
  b.Cylinder("lid", 0.6 * rxy, 0.003, Vec3(0, 0, 2 * rz - 0.001), acc, Density(350));
  b.Sphere("knob", 0.006, Vec3(0, 0, 2 * rz + 0.005), acc, Density(350));
  const double sp = rng.Uniform(0.006, 0.009);
  b.Capsule("spout", sp, Vec3(0, 0.7 * rx, 0.8 * rz), Vec3(0, rx + 0.035, 1.6 * rz), body,
            Density(350));
  const double hr = 0.005;
  b.Capsule("handle_top", hr, Vec3(0, -0.8 * rx, 1.5 * rz), Vec3(0, -rx - 0.025, 1.4 * rz), acc,
            Density(350));
  b.Capsule("handle_back", hr, Vec3(0, -rx - 0.025, 1.4 * rz), Vec3(0, -rx - 0.025, 0.6 * rz), acc,
            Density(350));
  b.Capsule("handle_low", hr, Vec3(0, -rx - 0.025, 0.6 * rz), Vec3(0, -0.8 * rx, 0.5 * rz), acc,
            Density(350));
  SetGrasp(s, 0, 0, rz + 0.006, 0, 2 * rxy);
}

// Hollow vessel walls + bottom; returns the material used. The wall ring starts half-way up
// the 8 mm bottom disc, not on the table: only the disc touches the table (5 contacts instead
// of ~70 when every wall box also stood on it, which tripled a pour scene's constraint rows).
// The walls' inner faces are where they were (r_in at z = 0, flared); the rim is unchanged.
std::string Vessel(Builder& b, Rng& rng, const Palette& p, double r_in, double thick, double height,
                   double flare, int n, double rho) {
  const std::string m = BodyMaterial(b, rng, p);
  b.Cylinder("bottom", r_in + thick, 0.004, Vec3(0, 0, 0.004), m, Density(rho));
  const double z0 = 0.004;
  b.Ring("wall", r_in + z0 * std::tan(flare), thick, z0, height - z0, flare, n, m, Density(rho));
  return m;
}

void MakeMug(ObjectSpec& s, Rng& rng, Builder& b) {
  const double r_in = rng.Uniform(0.036, 0.045), h = rng.Uniform(0.08, 0.10), t = 0.005;
  const Palette p = RandomPalette(rng);
  const std::string m = Vessel(b, rng, p, r_in, t, h, 0.0, 16, 900);
  const double hx = r_in + t, hw = 0.006;
  b.Box("handle_top", Vec3(0.012, hw, 0.005), Vec3(hx + 0.010, 0, 0.8 * h), "", m, Density(900));
  b.Box("handle_bottom", Vec3(0.012, hw, 0.005), Vec3(hx + 0.010, 0, 0.25 * h), "", m,
        Density(900));
  b.Box("handle_grip", Vec3(0.005, hw, 0.275 * h + 0.005), Vec3(hx + 0.020, 0, 0.525 * h), "", m,
        Density(900));
  SetPourTarget(s, h, r_in, r_in, kMugPourBottleneckAbove);
}

void MakeBowl(ObjectSpec& s, Rng& rng, Builder& b) {
  const double r_in = rng.Uniform(0.045, 0.06), h = rng.Uniform(0.045, 0.065),
               flare = rng.Uniform(0.25, 0.5);
  const Palette p = RandomPalette(rng);
  Vessel(b, rng, p, r_in, 0.006, h, flare, 20, 900);
  SetPourTarget(s, h, r_in, r_in + h * std::tan(flare));
}

void MakePan(ObjectSpec& s, Rng& rng, Builder& b) {
  const double r_in = rng.Uniform(0.075, 0.09), h = rng.Uniform(0.035, 0.05),
               flare = rng.Uniform(0.1, 0.3);
  Palette p = RandomPalette(rng);
  p.main = Hsv(0, 0, rng.Uniform(0.12, 0.35));  // dark pans, coloured handles
  Vessel(b, rng, p, r_in, 0.005, h, flare, 24, 1500);
  const double L = rng.Uniform(0.10, 0.14), r_out = r_in + h * std::tan(flare) + 0.005;
  b.Box("handle", Vec3(L / 2, 0.011, 0.006), Vec3(r_out + L / 2 - 0.005, 0, 0.6 * h), "",
        b.FlatMaterial(p.accent, 0.2), Density(600));
  SetPourTarget(s, h, r_in, r_in + h * std::tan(flare));
}

// Bottle body (cylinder, shoulder, neck); returns the neck top height.
double BottleBody(Builder& b, Rng& rng, const Palette& p, double r, double h_body, double neck_r,
                  double neck_len) {
  const std::string m = BodyMaterial(b, rng, p);
  b.Cylinder("body", r, h_body / 2, Vec3(0, 0, h_body / 2), m, Density(500));
  const double sh = rng.Uniform(0.02, 0.035);
  b.Frustum("shoulder", r, neck_r + 0.002, h_body, h_body + sh, m, 24, Density(500));
  b.Cylinder("neck", neck_r, neck_len / 2, Vec3(0, 0, h_body + sh + neck_len / 2), m, Density(500));
  b.Cylinder("label", r + 0.0008, h_body * 0.22, Vec3(0, 0, h_body * 0.5), b.FlatMaterial(p.accent),
             "contype=\"0\" conaffinity=\"0\" mass=\"0.001\"");
  return h_body + sh + neck_len;
}

void MakeBottle(ObjectSpec& s, Rng& rng, Builder& b) {
  s.free_joint = false;  // a bottle being capped stands on the table (welded)
  const double r = rng.Uniform(0.028, 0.036), hb = rng.Uniform(0.10, 0.14);
  const double neck_r = rng.Uniform(0.011, 0.0135), neck_len = 0.026;
  const Palette p = RandomPalette(rng);
  const double top = BottleBody(b, rng, p, r, hb, neck_r, neck_len);
  // The held cap: a hollow ring over the neck plus a top disc; inner clearance 2.5 mm.
  Builder h("held_");
  const double c_in = neck_r + 0.0025, c_t = 0.0045, c_h = 0.02, c_top = 0.003;
  const std::string cm = h.FlatMaterial(p.accent, 0.4);
  h.Ring("cap_wall", c_in, c_t, 0.0, c_h, 0.0, 12, cm, Density(700));
  h.Cylinder("cap_top", c_in + c_t, c_top / 2, Vec3(0, 0, c_h - c_top / 2), cm, Density(700));
  s.held_body = h.body();
  s.mjcf_assets += h.assets();
  // Fingertips 3 mm above the cap's lower edge.
  s.held_in_gripper = {0, 0, -kFingerLength - 0.003, 0};
  s.params["neck_top_z"] = top;
  s.params["neck_radius"] = neck_r;
  s.params["cap_inner_depth"] = c_h - c_top;
  s.params["cap_height"] = c_h;
  s.params["radial_clearance"] = 0.004;
  // "grasp" point: where the cap's lower edge is when seated.
  s.params["grasp_x"] = 0;
  s.params["grasp_y"] = 0;
  s.params["grasp_z"] = top - (c_h - c_top);
  s.params["grasp_yaw"] = 0;
  s.params["grasp_width"] = 2 * (c_in + c_t);
  s.bottleneck_in_object =
      EndEffectorWithCameraAbove(0, 0, top + 0.003 + kFingerLength + kBottleneckAbove, 0);
}

void MakeScrewBottle(ObjectSpec& s, Rng& rng, Builder& b) {
  s.free_joint = false;  // held still while its cap is turned
  const double r = rng.Uniform(0.028, 0.036), hb = rng.Uniform(0.09, 0.13);
  const double neck_r = rng.Uniform(0.011, 0.013), neck_len = 0.012;
  const Palette p = RandomPalette(rng);
  const double top = BottleBody(b, rng, p, r, hb, neck_r, neck_len);
  const double cap_r = rng.Uniform(0.015, 0.019), cap_h = 0.022;
  const std::string cm = b.FlatMaterial(p.accent, 0.5);
  b.BeginBody("cap", Vec3(0, 0, top));
  // A threaded cap: a hinge about the bottle axis with dry friction (what a thread feels like).
  b.Joint("cap_hinge", "type=\"hinge\" axis=\"0 0 1\" frictionloss=\"" +
                           mjcf::Num(rng.Uniform(0.02, 0.04)) +
                           "\" damping=\"0.002\" armature=\"0.0002\"");
  b.Cylinder("cap", cap_r, cap_h / 2, Vec3(0, 0, cap_h / 2), cm, Density(700));
  for (int i = 0; i < 6; ++i) {  // grip ridges, visual only (they also show the rotation)
    const double a = kPi * i / 6;
    b.Box("cap_ridge" + std::to_string(i), Vec3(cap_r + 0.0008, 0.0012, cap_h * 0.4),
          Vec3(0, 0, cap_h / 2), mjcf::QuatZ(a),
          b.FlatMaterial(p.main * 0.8 + Eigen::Vector4d(0, 0, 0, 0.2)),
          "contype=\"0\" conaffinity=\"0\" mass=\"0.0005\"");
  }
  b.EndBody();
  s.params["cap_z"] = top;
  s.params["cap_radius"] = cap_r;
  s.params["unscrew_angle"] = kPi;
  SetGrasp(s, 0, 0, top + 0.004, 0, 2 * cap_r);
}

void MakeToaster(ObjectSpec& s, Rng& rng, Builder& b) {
  s.free_joint = false;
  const double hx = rng.Uniform(0.08, 0.1), hy = rng.Uniform(0.05, 0.065),
               H = rng.Uniform(0.15, 0.18);
  const double slot_hl = rng.Uniform(0.058, 0.064), slot_hw = rng.Uniform(0.0105, 0.0125);
  const double depth = rng.Uniform(0.11, 0.125);
  Palette p = RandomPalette(rng);
  if (rng.Chance(0.5)) p.main = Hsv(0, 0, rng.Uniform(0.6, 0.85));  // brushed steel
  const std::string m = BodyMaterial(b, rng, p);
  const double floor_z = H - depth;
  b.Box("base", Vec3(hx, hy, floor_z / 2), Vec3(0, 0, floor_z / 2), "", m, Density(600));
  const double side_hw = (hy - slot_hw) / 2, wall_h = depth / 2;
  b.Box("side_a", Vec3(hx, side_hw, wall_h), Vec3(0, slot_hw + side_hw, floor_z + wall_h), "", m,
        Density(600));
  b.Box("side_b", Vec3(hx, side_hw, wall_h), Vec3(0, -slot_hw - side_hw, floor_z + wall_h), "", m,
        Density(600));
  const double end_hl = (hx - slot_hl) / 2;
  b.Box("end_a", Vec3(end_hl, slot_hw, wall_h), Vec3(slot_hl + end_hl, 0, floor_z + wall_h), "", m,
        Density(600));
  b.Box("end_b", Vec3(end_hl, slot_hw, wall_h), Vec3(-slot_hl - end_hl, 0, floor_z + wall_h), "", m,
        Density(600));
  const std::string acc = b.FlatMaterial(p.accent, 0.3);
  b.Box("lever", Vec3(0.012, 0.008, 0.005), Vec3(hx + 0.01, 0, H * 0.7), "", acc, Density(600));
  b.Box("dial", Vec3(0.008, 0.002, 0.008), Vec3(-0.5 * hx, -hy - 0.002, 0.5 * H), "", acc,
        "contype=\"0\" conaffinity=\"0\" mass=\"0.001\"");
  s.params["top_z"] = H;
  s.params["slot_half_length"] = slot_hl;
  s.params["slot_half_width"] = slot_hw;
  s.params["insert_depth"] = 0.06;
  // The held slice: thin along x (the closing axis), wide along y... so the slot runs along y
  // in the gripper frame; the toaster slot runs along its x axis, hence grasp yaw = pi/2.
  Builder h("held_");
  const double sh_x = 0.006, sh_y = rng.Uniform(0.045, 0.05), sh_z = rng.Uniform(0.05, 0.056);
  const std::string crumb =
      h.TexturedMaterial("flat", Hsv(0.1, 0.35, 0.95), Hsv(0.09, 0.4, 0.85), "random", 0.05, 0.05);
  const std::string crust = h.FlatMaterial(Hsv(0.07, 0.7, 0.55), 0.1);
  h.Box("slice", Vec3(sh_x, sh_y, sh_z), Vec3(0, 0, sh_z), "", crumb, Density(300));
  h.Capsule("crust", sh_x, Vec3(0, -sh_y + sh_x, 2 * sh_z), Vec3(0, sh_y - sh_x, 2 * sh_z), crust,
            Density(300));
  s.held_body = h.body();
  s.mjcf_assets += h.assets();
  // Fingertips 2.5 cm below the slice's top, the pads (2.4 cm wide) 1.6 cm from the slice's
  // end on the camera's side: the slice hangs away from the camera, which is at -y of the yaw
  // frame that held_in_gripper is in (+y_E). Held by its middle it reached to 2 cm of the
  // camera's axis and covered 5-6% of the wrist view at the bottleneck, and with it one end of
  // the toaster, in every observation.
  const double off_centre = sh_y - 0.016;
  s.held_in_gripper = {0, off_centre, -kFingerLength + 0.025 - 2 * sh_z, 0};
  s.params["slice_height"] = 2 * sh_z;
  // The end-effector where the slice's centre is over the slot's: +y of the yaw frame is -x of
  // the toaster at grasp yaw pi/2.
  s.params["grasp_x"] = off_centre;
  s.params["grasp_y"] = 0;
  s.params["grasp_z"] = H + 0.01;
  s.params["grasp_yaw"] = kPi / 2;
  s.params["grasp_width"] = 2 * sh_x;
  // The camera above the slot's centre, 32 cm above the top: the toaster's whole length (up to
  // 20 cm) in the view with 2.3 cm to spare at each end (the view is 25 cm across there); at
  // 26-28 cm, where it was, its ends touched the image's edges. The slice's bottom is then
  // 18-20 cm above the top.
  s.bottleneck_in_object = EndEffectorWithCameraAbove(0, 0, H + 0.32, kPi / 2);
}

void MakeBanana(ObjectSpec& s, Rng& rng, Builder& b) {
  const double R = rng.Uniform(0.10, 0.14), span = rng.Uniform(0.9, 1.3),
               r = rng.Uniform(0.015, 0.018);
  const Eigen::Vector4d yellow =
      Hsv(rng.Uniform(0.12, 0.16), rng.Uniform(0.6, 0.9), rng.Uniform(0.8, 0.95));
  const std::string m = b.TexturedMaterial("flat", yellow, yellow * 0.8, "random", 0.03, 0.2);
  const int n = 6;
  // An arc in the x-y plane bulging towards +x, centred so its middle is at the origin.
  auto pt = [&](double a) { return Vec3(R * std::cos(a) - R, R * std::sin(a), r); };
  for (int i = 0; i < n; ++i) {
    const double a0 = -span / 2 + span * i / n, a1 = -span / 2 + span * (i + 1) / n;
    // Constant radius so the banana lies flat; the ends taper with smaller visual-only caps.
    b.Capsule("seg" + std::to_string(i), r, pt(a0), pt(a1), m, Density(900));
  }
  b.Sphere("stem", r * 0.45, pt(span / 2 + 0.05), b.FlatMaterial(Hsv(0.08, 0.6, 0.3)),
           Density(900));
  SetGrasp(s, 0, 0, 0.008, 0, 2 * r);
}

void MakeKettle(ObjectSpec& s, Rng& rng, Builder& b) {
  const double r = rng.Uniform(0.045, 0.055), h = rng.Uniform(0.10, 0.13);
  const Palette p = RandomPalette(rng);
  const std::string m = BodyMaterial(b, rng, p), acc = b.FlatMaterial(Hsv(0, 0, 0.15), 0.3);
  b.Frustum("body", r, r * 0.8, 0.0, h, m, 24, Density(200));
  const double H = h + 0.045, br = 0.008;
  // A top handle bar along y, between two posts: grasped across x.
  b.Capsule("bar", br, Vec3(0, -0.035, H), Vec3(0, 0.035, H), acc, Density(200));
  b.Capsule("post_a", 0.006, Vec3(0, -0.035, H), Vec3(0, -0.035, h - 0.002), acc, Density(200));
  b.Capsule("post_b", 0.006, Vec3(0, 0.035, H), Vec3(0, 0.035, h - 0.002), acc, Density(200));
  b.Capsule("spout", 0.008, Vec3(r * 0.7, 0, 0.3 * h), Vec3(r + 0.03, 0, 0.75 * h), m,
            Density(200));
  SetGrasp(s, 0, 0, H - 0.02, 0, 2 * br);
}

void MakeTin(ObjectSpec& s, Rng& rng, Builder& b) {
  const double r = rng.Uniform(0.03, 0.038), h = rng.Uniform(0.045, 0.07);
  const Palette p = RandomPalette(rng);
  b.Cylinder("body", r, h / 2, Vec3(0, 0, h / 2), BodyMaterial(b, rng, p), Density(400));
  b.Cylinder("lid", r + 0.0015, 0.005, Vec3(0, 0, h - 0.005), b.FlatMaterial(p.accent, 0.8),
             Density(400));
  SetGrasp(s, 0, 0, h - 0.035, 0, 2 * r + 0.003);
}

void MakeJar(ObjectSpec& s, Rng& rng, Builder& b) {
  const double r = rng.Uniform(0.027, 0.034), h = rng.Uniform(0.08, 0.11);
  const Palette p = RandomPalette(rng);
  b.Cylinder("body", r, h / 2, Vec3(0, 0, h / 2), BodyMaterial(b, rng, p), Density(500));
  b.Cylinder("lid", r + 0.002, 0.008, Vec3(0, 0, h + 0.008), b.FlatMaterial(p.accent, 0.7),
             Density(500));
  SetGrasp(s, 0, 0, h + 0.016 - 0.04, 0, 2 * r);
}

void MakeSoap(ObjectSpec& s, Rng& rng, Builder& b) {
  const double a = rng.Uniform(0.045, 0.06), c = rng.Uniform(0.026, 0.034),
               t = rng.Uniform(0.016, 0.022);
  const Palette p = RandomPalette(rng);
  b.Ellipsoid("bar", Vec3(c, a, t), Vec3(0, 0, t), BodyMaterial(b, rng, p), Density(900));
  SetGrasp(s, 0, 0, 0.009, 0, 2 * c);
}

void MakeFlask(ObjectSpec& s, Rng& rng, Builder& b) {
  const double r = rng.Uniform(0.029, 0.035), h = rng.Uniform(0.15, 0.19);
  const Palette p = RandomPalette(rng);
  b.Cylinder("body", r, h / 2, Vec3(0, 0, h / 2), BodyMaterial(b, rng, p), Density(250));
  b.Cylinder("cap", r * 0.9, 0.015, Vec3(0, 0, h + 0.015), b.FlatMaterial(p.accent, 0.4),
             Density(250));
  SetGrasp(s, 0, 0, h + 0.03 - 0.04, 0, 2 * r * 0.9);
}

void MakeJug(ObjectSpec& s, Rng& rng, Builder& b) {
  const double r_in = rng.Uniform(0.042, 0.05), h = rng.Uniform(0.10, 0.13), t = 0.005;
  const Palette p = RandomPalette(rng);
  const std::string m = Vessel(b, rng, p, r_in, t, h, -0.06, 18, 900);
  const double ro = r_in + t;
  b.Box("spout", Vec3(0.012, 0.016, 0.003), Vec3(-ro - 0.004, 0, h - 0.004), mjcf::QuatZY(0, 0.4),
        m, Density(900));
  b.Capsule("handle_top", 0.006, Vec3(ro - 0.004, 0, 0.85 * h), Vec3(ro + 0.03, 0, 0.8 * h), m,
            Density(900));
  b.Capsule("handle_grip", 0.006, Vec3(ro + 0.03, 0, 0.8 * h), Vec3(ro + 0.025, 0, 0.3 * h), m,
            Density(900));
  b.Capsule("handle_low", 0.006, Vec3(ro + 0.025, 0, 0.3 * h), Vec3(ro - 0.004, 0, 0.25 * h), m,
            Density(900));
  const double r_top = r_in - h * std::tan(0.06);
  SetPourTarget(s, h, r_in, r_top);
}

void MakeVase(ObjectSpec& s, Rng& rng, Builder& b) {
  const double r_in = rng.Uniform(0.038, 0.046), h = rng.Uniform(0.14, 0.19),
               flare = rng.Uniform(0.0, 0.12);
  const Palette p = RandomPalette(rng);
  Vessel(b, rng, p, r_in, 0.006, h, flare, 18, 1200);
  b.Cylinder("foot", r_in + 0.012, 0.006, Vec3(0, 0, 0.006), b.FlatMaterial(p.accent, 0.6),
             Density(2000));
  SetPourTarget(s, h, r_in, r_in + h * std::tan(flare));
}

void MakePot(ObjectSpec& s, Rng& rng, Builder& b) {
  const double r_in = rng.Uniform(0.06, 0.075), h = rng.Uniform(0.065, 0.085), t = 0.005;
  Palette p = RandomPalette(rng);
  Vessel(b, rng, p, r_in, t, h, 0.0, 22, 1200);
  const std::string acc = b.FlatMaterial(Hsv(0, 0, 0.12), 0.2);
  for (int side = -1; side <= 1; side += 2) {
    b.Box(side < 0 ? "handle_a" : "handle_b", Vec3(0.012, 0.022, 0.005),
          Vec3(side * (r_in + t + 0.01), 0, 0.85 * h), "", acc, Density(1200));
  }
  SetPourTarget(s, h, r_in, r_in);
}

void MakeBucket(ObjectSpec& s, Rng& rng, Builder& b) {
  const double r_in = rng.Uniform(0.05, 0.06), h = rng.Uniform(0.08, 0.1),
               flare = rng.Uniform(0.12, 0.25);
  const Palette p = RandomPalette(rng);
  Vessel(b, rng, p, r_in, 0.005, h, flare, 20, 1000);
  const double ro = r_in + h * std::tan(flare) + 0.006;
  const std::string acc = b.FlatMaterial(Hsv(0, 0, 0.6), 0.9);
  b.Sphere("ear_a", 0.007, Vec3(ro, 0, 0.9 * h), acc, Density(1000));
  b.Sphere("ear_b", 0.007, Vec3(-ro, 0, 0.9 * h), acc, Density(1000));
  SetPourTarget(s, h, r_in, r_in + h * std::tan(flare));
}

using Generator = void (*)(ObjectSpec&, Rng&, Builder&);
const std::map<std::string, Generator>& Generators() {
  static const std::map<std::string, Generator> k = {
      {"can", MakeCan},         {"cup", MakeCup},
      {"box", MakeBox},         {"teapot", MakeTeapot},
      {"mug", MakeMug},         {"bowl", MakeBowl},
      {"pan", MakePan},         {"bottle", MakeBottle},
      {"toaster", MakeToaster}, {"screwbottle", MakeScrewBottle},
      {"banana", MakeBanana},   {"kettle", MakeKettle},
      {"tin", MakeTin},         {"jar", MakeJar},
      {"soap", MakeSoap},       {"flask", MakeFlask},
      {"jug", MakeJug},         {"vase", MakeVase},
      {"pot", MakePot},         {"bucket", MakeBucket}};
  return k;
}

std::string JoinNames(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) {
    if (!s.empty()) s.append(", ");
    s.append(x);
  }
  return s;
}

// Levenshtein distance for "did you mean" suggestions.
size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (size_t j = 1; j <= b.size(); ++j)
      cur[j] =
          std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::vector<std::string> ClosestNames(const std::string& name,
                                      const std::vector<std::string>& names, size_t k) {
  std::vector<std::pair<size_t, std::string>> scored;
  for (const auto& n : names) {
    size_t d = EditDistance(name, n);
    if (n.find(name) != std::string::npos || name.find(n) != std::string::npos) d = d / 3;
    scored.emplace_back(d, n);
  }
  std::sort(scored.begin(), scored.end());
  std::vector<std::string> out;
  for (size_t i = 0; i < std::min(k, scored.size()); ++i) out.push_back(scored[i].second);
  return out;
}

void CheckPrefixes(const std::string& text, const std::string& prefix, const std::string& what,
                   const std::string& object) {
  static const std::regex kName("\\bname=\"([^\"]*)\"");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), kName);
       it != std::sregex_iterator(); ++it) {
    const std::string n = (*it)[1].str();
    if (n.rfind(prefix, 0) != 0 && n.rfind("particle_", 0) != 0)
      throw std::invalid_argument("object '" + object + "': " + what + " name \"" + n +
                                  "\" must start with \"" + prefix + "\"");
  }
}

}  // namespace

const std::vector<std::string>& TrainingClasses() {
  static const std::vector<std::string> k = [] {
    std::vector<std::string> v;
    for (const auto& c : Classes())
      if (c.training) v.push_back(c.name);
    return v;
  }();
  return k;
}

const std::vector<std::string>& UnseenClasses() {
  static const std::vector<std::string> k = [] {
    std::vector<std::string> v;
    for (const auto& c : Classes())
      if (!c.training) v.push_back(c.name);
    return v;
  }();
  return k;
}

namespace {
const ClassInfo& ClassOf(const std::string& object_class) {
  for (const auto& c : Classes())
    if (c.name == object_class) return c;
  std::vector<std::string> all;
  for (const auto& c : Classes()) all.push_back(c.name);
  throw std::invalid_argument("unknown object class '" + object_class +
                              "'; known classes: " + JoinNames(all));
}
}  // namespace

const std::string& TaskOfClass(const std::string& object_class) {
  return ClassOf(object_class).task;
}

void CheckTask(const std::string& task) {
  if (std::find(kTasks.begin(), kTasks.end(), task) == kTasks.end())
    throw std::invalid_argument("unknown task '" + task + "'; expected one of " +
                                JoinNames(kTasks));
}

void CheckSplit(const std::string& split) {
  if (std::find(kSplits.begin(), kSplits.end(), split) == kSplits.end())
    throw std::invalid_argument("unknown split '" + split + "'; expected one of " +
                                JoinNames(kSplits));
}

ObjectSpec MakeObject(const std::string& object_class, const std::string& split, int index,
                      std::uint64_t seed) {
  const std::string& task = TaskOfClass(object_class);
  CheckSplit(split);
  ObjectSpec s;
  s.name = object_class + "_" + split + "_" + std::to_string(index);
  s.object_class = object_class;
  s.task = task;
  s.split = split;
  s.rotational_symmetry = ClassOf(object_class).rotational_symmetry;
  s.catalog_seed = seed;
  Rng rng(mjcf::HashCombine(seed, s.name));
  Builder b("object_");
  Generators().at(object_class)(s, rng, b);
  if (task == "pour") PourCup(s, rng);
  if (task == "grasp") {
    s.params["lift_height"] = 0.10;
    s.params["hold_time"] = 2.0;
  }
  s.mjcf_body = b.body();
  s.mjcf_assets = b.assets() + s.mjcf_assets;
  return s;
}

void ValidateObjectSpec(const ObjectSpec& spec) {
  if (spec.name.empty()) throw std::invalid_argument("object spec: empty name");
  const std::string who = spec.name;
  CheckTask(spec.task);
  CheckSplit(spec.split);
  if (spec.object_class.empty()) throw std::invalid_argument("object '" + who + "': empty class");
  if (spec.mjcf_body.empty()) throw std::invalid_argument("object '" + who + "': empty mjcf_body");
  if (spec.rotational_symmetry < 0 || spec.rotational_symmetry > kMaxRotationalSymmetry)
    throw std::invalid_argument("object '" + who + "': rotational_symmetry " +
                                std::to_string(spec.rotational_symmetry) +
                                ": expected 0 (continuous), 1 (none) or an order 2.." +
                                std::to_string(kMaxRotationalSymmetry));
  CheckPrefixes(spec.mjcf_body, "object_", "body fragment", who);
  CheckPrefixes(spec.held_body, "held_", "held fragment", who);
  static const std::map<std::string, std::vector<std::string>> kRequired = {
      {"grasp", {"lift_height", "hold_time"}},
      {"pour", {"rim_z", "opening_radius", "pour_fraction"}},
      {"close_bottle", {"neck_top_z", "neck_radius", "cap_inner_depth", "radial_clearance"}},
      {"insert_bread", {"top_z", "slot_half_length", "slot_half_width", "insert_depth"}},
      {"unscrew", {"unscrew_angle"}}};
  for (const auto& p : kRequired.at(spec.task))
    if (!spec.params.count(p))
      throw std::invalid_argument("object '" + who + "': task " + spec.task + " needs param \"" +
                                  p + "\"");
  if ((spec.task == "pour" || spec.task == "close_bottle" || spec.task == "insert_bread") &&
      spec.held_body.empty())
    throw std::invalid_argument("object '" + who + "': task " + spec.task +
                                " needs a held object (held_body)");
}

Catalog Catalog::Procedural(std::uint64_t seed) {
  Catalog c;
  for (const auto& cls : TrainingClasses()) c.Add(MakeObject(cls, "train", 0, seed));
  for (const auto& cls : TrainingClasses())
    for (int i = 0; i < IntraCounts().at(cls); ++i) c.Add(MakeObject(cls, "intra", i, seed));
  for (const auto& cls : UnseenClasses()) c.Add(MakeObject(cls, "inter", 0, seed));
  return c;
}

std::vector<ObjectSpec> Catalog::Split(const std::string& split) const {
  CheckSplit(split);
  std::vector<ObjectSpec> out;
  for (const auto& o : objects_)
    if (o.split == split) out.push_back(o);
  return out;
}

std::vector<std::string> Catalog::Names() const {
  std::vector<std::string> v;
  for (const auto& o : objects_) v.push_back(o.name);
  return v;
}

bool Catalog::Contains(const std::string& name) const {
  return std::any_of(objects_.begin(), objects_.end(),
                     [&](const ObjectSpec& o) { return o.name == name; });
}

const ObjectSpec& Catalog::Get(const std::string& name) const {
  for (const auto& o : objects_)
    if (o.name == name) return o;
  throw std::out_of_range("unknown object '" + name +
                          "'; closest names: " + JoinNames(ClosestNames(name, Names(), 5)) + " (" +
                          std::to_string(objects_.size()) + " objects in the catalog)");
}

void Catalog::Add(ObjectSpec spec) {
  ValidateObjectSpec(spec);
  if (Contains(spec.name))
    throw std::invalid_argument("catalog: duplicate object name '" + spec.name + "'");
  objects_.push_back(std::move(spec));
}

// ---------------- user objects ----------------

namespace {

std::string ReadText(const std::filesystem::path& p, const std::string& who) {
  std::ifstream f(p, std::ios::binary);
  if (!f) throw std::runtime_error(who + ": cannot read file " + p.string());
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// Prefixes every name="..." and every reference to those names with `prefix` (user fragments
// may use plain names).
std::string PrefixNames(std::string text, const std::string& prefix) {
  static const std::regex kName(
      "\\b(name|mesh|material|texture|joint|body1|body2)=\"(?!"
      "object_)([^\"]+)\"");
  return std::regex_replace(text, kName, "$1=\"" + prefix + "$2\"");
}

}  // namespace

ObjectSpec LoadUserObject(const std::filesystem::path& spec_path) {
  const std::string who = "user object spec " + spec_path.string();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(ReadText(spec_path, who));
  } catch (const nlohmann::json::parse_error& e) {
    throw std::runtime_error(who + ": invalid JSON: " + e.what());
  }
  if (!j.is_object()) throw std::runtime_error(who + ": expected a JSON object at the top level");
  auto field = [&](const char* key) -> const nlohmann::json& {
    if (!j.contains(key)) throw std::runtime_error(who + ": missing field \"" + key + "\"");
    return j.at(key);
  };
  auto str = [&](const char* key) {
    const auto& v = field(key);
    if (!v.is_string())
      throw std::runtime_error(who + ": field \"" + std::string(key) + "\" must be a string, got " +
                               v.dump());
    return v.get<std::string>();
  };
  // An optional positive number: a type error names the field (nlohmann's would not).
  auto positive = [&](const char* key, double fallback) {
    if (!j.contains(key)) return fallback;
    const auto& v = j.at(key);
    if (!v.is_number() || !std::isfinite(v.get<double>()) || !(v.get<double>() > 0))
      throw std::runtime_error(who + ": field \"" + std::string(key) +
                               "\" must be a finite number > 0, got " + v.dump());
    return v.get<double>();
  };
  ObjectSpec s;
  s.name = str("name");
  s.object_class = str("class");
  s.task = str("task");
  s.split = j.contains("split") ? str("split") : "train";
  try {
    CheckTask(s.task);
    CheckSplit(s.split);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(who + ": " + e.what());
  }
  const auto& bn = field("bottleneck");
  if (!bn.is_array() || bn.size() != 4 ||
      !std::all_of(bn.begin(), bn.end(), [](const auto& x) { return x.is_number(); }))
    throw std::runtime_error(
        who + ": field \"bottleneck\" must be [x, y, z, theta] (4 numbers, object frame, m/rad)");
  s.bottleneck_in_object = {bn[0].get<double>(), bn[1].get<double>(), bn[2].get<double>(),
                            bn[3].get<double>()};
  const double scale = positive("scale", 1.0);
  if (j.contains("free")) {
    if (!j.at("free").is_boolean())
      throw std::runtime_error(who + ": field \"free\" must be true or false, got " +
                               j.at("free").dump());
    s.free_joint = j.at("free").get<bool>();
  }
  if (j.contains("rotational_symmetry")) {
    // Compared as a 64-bit integer: a value read into an int would wrap into the range (one
    // above 2^63 reads as negative, also refused).
    const auto& v = j.at("rotational_symmetry");
    if (!v.is_number_integer() || v.get<std::int64_t>() < 0 ||
        v.get<std::int64_t>() > kMaxRotationalSymmetry)
      throw std::runtime_error(who +
                               ": field \"rotational_symmetry\" must be an integer: 0 "
                               "(continuous), 1 (none, the default) or an order 2.." +
                               std::to_string(kMaxRotationalSymmetry) + ", got " + v.dump());
    s.rotational_symmetry = static_cast<int>(v.get<std::int64_t>());
  }
  Eigen::Vector4d rgba(0.7, 0.7, 0.7, 1);
  if (j.contains("rgba")) {
    const auto& c = j.at("rgba");
    const bool ok =
        c.is_array() && c.size() == 4 && std::all_of(c.begin(), c.end(), [](const auto& x) {
          return x.is_number() && x.template get<double>() >= 0 && x.template get<double>() <= 1;
        });
    if (!ok)
      throw std::runtime_error(who +
                               ": field \"rgba\" must be [r, g, b, a], 4 numbers in [0, 1], "
                               "got " +
                               c.dump());
    for (int i = 0; i < 4; ++i) rgba[i] = c[i].get<double>();
  }
  const std::filesystem::path dir = spec_path.parent_path();
  const bool has_mesh = j.contains("mesh"), has_mjcf = j.contains("mjcf");
  if (has_mesh == has_mjcf)
    throw std::runtime_error(who +
                             ": give exactly one of \"mesh\" (an .obj or .stl file) or \"mjcf\" "
                             "(an MJCF body fragment file)");
  if (has_mesh) {
    const std::filesystem::path mesh = std::filesystem::absolute(dir / str("mesh"));
    std::string ext = mesh.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (ext != ".obj" && ext != ".stl")
      throw std::runtime_error(who + ": field \"mesh\": expected an .obj or .stl file, got " +
                               mesh.string());
    if (!std::filesystem::exists(mesh))
      throw std::runtime_error(who + ": field \"mesh\": file not found: " + mesh.string());
    const double mass = positive("mass", 0.2);
    // MuJoCo uses the mesh's convex hull for contacts; the visual keeps the full mesh. The path
    // is the user's: escaped, so that a quote or an ampersand in it cannot break the MJCF.
    s.mjcf_assets = "<mesh name=\"object_user_mesh\" file=\"" + mjcf::XmlAttribute(mesh.string()) +
                    "\" scale=\"" + mjcf::Num(scale) + " " + mjcf::Num(scale) + " " +
                    mjcf::Num(scale) + "\"/>\n<material name=\"object_user_mat\" rgba=\"" +
                    mjcf::Rgba(rgba) + "\"/>\n";
    s.mjcf_body =
        "<geom name=\"object_user\" type=\"mesh\" mesh=\"object_user_mesh\" "
        "material=\"object_user_mat\" mass=\"" +
        mjcf::Num(mass) + "\"/>\n";
  } else {
    const std::filesystem::path frag = dir / str("mjcf");
    s.mjcf_body = PrefixNames(ReadText(frag, who + ": field \"mjcf\""), "object_");
    if (j.contains("mjcf_assets"))
      s.mjcf_assets = PrefixNames(ReadText(dir / str("mjcf_assets"), who), "object_");
  }
  if (j.contains("params")) {
    const auto& p = j.at("params");
    if (!p.is_object())
      throw std::runtime_error(who + ": field \"params\" must be an object of numbers");
    for (auto it = p.begin(); it != p.end(); ++it) {
      if (!it.value().is_number())
        throw std::runtime_error(who + ": params." + it.key() + " must be a number");
      s.params[it.key()] = it.value().get<double>();
    }
  }
  // Defaults of the task parameters that need no geometry.
  if (s.task == "grasp") {
    s.params.emplace("lift_height", 0.10);
    s.params.emplace("hold_time", 2.0);
  }
  if (!s.params.count("grasp_z")) {
    s.params["grasp_x"] = s.bottleneck_in_object.x;
    s.params["grasp_y"] = s.bottleneck_in_object.y;
    s.params["grasp_z"] =
        std::max(0.008, s.bottleneck_in_object.z - kFingerLength - kBottleneckAbove);
    s.params["grasp_yaw"] = s.bottleneck_in_object.theta;
  }
  try {
    ValidateObjectSpec(s);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(who + ": " + e.what());
  }
  return s;
}

}  // namespace rarbot::sim
