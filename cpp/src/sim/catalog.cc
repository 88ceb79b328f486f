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
//   close_bottle: "neck_top_z", "neck_radius", "cap_inner_depth", "radial_clearance" (0.004),
//             "cap_inner_radius"
//   insert_bread: "top_z", "slot_half_length", "slot_half_width", "insert_depth", "slice_height",
//             "slice_half_thickness", "slice_half_width"
//   unscrew:  "cap_z", "unscrew_angle" (pi)
#include "rarbot/sim/catalog.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <regex>
#include <sstream>
#include <stdexcept>

#include "../buffer/file_ops.h"  // private header of the buffer component: Sha256File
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

// The close-bottle bottleneck: the end-effector kBottleneckAbove above the cap seated on a neck
// whose top is at `neck_top` (fingertips 3 mm above the cap's lower edge, held_in_gripper).
Pose4 CloseBottleBottleneck(double neck_top) {
  return EndEffectorWithCameraAbove(0, 0, neck_top + 0.003 + kFingerLength + kBottleneckAbove, 0);
}

// The insert-bread bottleneck: the camera above the slot's centre, 32 cm above the toaster's
// top (MakeToaster says why), the gripper turned so the slice lies along the slot (object x).
constexpr double kToasterBottleneckAbove = 0.32;
Pose4 InsertBreadBottleneck(double top) {
  return EndEffectorWithCameraAbove(0, 0, top + kToasterBottleneckAbove, kPi / 2);
}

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
  s.params["cap_inner_radius"] = c_in;
  s.params["radial_clearance"] = 0.004;
  // "grasp" point: where the cap's lower edge is when seated.
  s.params["grasp_x"] = 0;
  s.params["grasp_y"] = 0;
  s.params["grasp_z"] = top - (c_h - c_top);
  s.params["grasp_yaw"] = 0;
  s.params["grasp_width"] = 2 * (c_in + c_t);
  s.bottleneck_in_object = CloseBottleBottleneck(top);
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
  s.params["slice_half_thickness"] = sh_x;
  s.params["slice_half_width"] = sh_y;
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
  s.bottleneck_in_object = InsertBreadBottleneck(H);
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
//
// The spec format is documented field by field in docs/objects.md. The loader is strict: an
// unknown field or parameter, a wrong type, a file that is not there, a mesh MuJoCo refuses, an
// object below the table or too wide for the open fingers is an error naming the spec file and
// the field, because each of these otherwise shows up much later as a failed episode.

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

// What a JSON value is, for "expected a number, got a string".
std::string JsonKind(const nlohmann::json& v) {
  if (v.is_string()) return "a string";
  if (v.is_boolean()) return "a boolean";
  if (v.is_number()) return "a number";
  if (v.is_array()) return "an array";
  if (v.is_object()) return "an object";
  return "null";
}

// The closest of `known` when `key` looks like a typo of it, else "".
std::string Suggest(const std::string& key, const std::vector<std::string>& known) {
  std::string best;
  size_t best_d = std::string::npos;
  for (const auto& k : known) {
    const size_t d = EditDistance(key, k);
    if (d < best_d) best_d = d, best = k;
  }
  return best_d <= std::max<size_t>(2, key.size() / 3) ? best : "";
}

std::string DidYouMean(const std::string& key, const std::vector<std::string>& known) {
  const std::string s = Suggest(key, known);
  return s.empty() ? "" : " (did you mean " + s + "?)";
}

const std::vector<std::string> kSpecFields = {
    "name",   "class",       "task",  "split",           "bottleneck", "mesh",
    "mjcf",   "mjcf_assets", "scale", "units",           "up_axis",    "pos",
    "quat",   "rgba",        "mass",  "collision_parts", "free",       "rotational_symmetry",
    "params", "comment",     "held"};
// Fields only the "mesh" route reads: an MJCF fragment sets its own sizes, masses and colours.
const std::vector<std::string> kMeshOnlyFields = {"scale", "units", "up_axis", "pos",
                                                  "quat",  "rgba",  "mass",    "collision_parts"};
// Parameters of every task (the grasp point, see the header comment of this file) and of each
// task (tasks.cc checks success with them, demonstrator.cc plans with them).
const std::vector<std::string> kGraspParams = {"grasp_x", "grasp_y", "grasp_z", "grasp_yaw",
                                               "grasp_width"};
const std::map<std::string, std::vector<std::string>>& TaskParams() {
  static const std::map<std::string, std::vector<std::string>> k = {
      {"grasp", {"lift_height", "hold_time"}},
      {"pour",
       {"rim_z", "opening_radius", "inner_radius_bottom", "pour_fraction", "particles",
        "particle_radius", "cup_height", "cup_inner_radius"}},
      {"close_bottle",
       {"neck_top_z", "neck_radius", "cap_inner_depth", "radial_clearance", "cap_height",
        "cap_inner_radius"}},
      {"insert_bread",
       {"top_z", "slot_half_length", "slot_half_width", "insert_depth", "slice_height",
        "slice_half_thickness", "slice_half_width"}},
      {"unscrew", {"cap_z", "cap_radius", "unscrew_angle"}}};
  return k;
}
// What a held object is for each task that needs one; a spec takes it from a catalog object of
// the task (its field held, e.g. kHeldExample's).
const std::map<std::string, std::string> kHeldObjectOfTask = {
    {"pour", "the cup with its particles"},
    {"close_bottle", "the cap"},
    {"insert_bread", "the bread slice"}};
constexpr double kMaxCapPlay = 0.003;   // the catalog's caps have 2.5 mm
constexpr double kMinSlotRoom = 0.003;  // the catalog's slots have 4.5 mm or more
const std::map<std::string, std::string> kHeldExample = {{"pour", "mug_train_0"},
                                                         {"close_bottle", "bottle_train_0"},
                                                         {"insert_bread", "toaster_train_0"}};
// A held-object task's parameters: those the held part fixes (copied from the catalog object,
// a spec may not set them) and those of the spec's own target, which it must give.
struct HeldTaskParams {
  std::vector<std::string> of_part, of_target;
  std::string target;  // what of_target describe, for the error
};
const std::map<std::string, HeldTaskParams>& HeldParams() {
  static const std::map<std::string, HeldTaskParams> k = {
      {"pour",
       {{"particles", "particle_radius", "cup_height", "cup_inner_radius"},
        {"rim_z", "opening_radius", "inner_radius_bottom"},
        "the container: its rim height, the opening's and the bottom's inner radius (m)"}},
      {"close_bottle",
       {{"cap_inner_depth", "cap_height", "cap_inner_radius"},
        {"neck_top_z", "neck_radius"},
        "the bottle: its neck's top height and radius (m)"}},
      {"insert_bread",
       {{"slice_height", "slice_half_thickness", "slice_half_width"},
        {"top_z", "slot_half_length", "slot_half_width"},
        "the toaster: its top height and the slot's half length (along the object's x) and half "
        "width (m)"}}};
  return k;
}

// Reads fields of one spec, each error naming the file and the field.
class SpecReader {
 public:
  SpecReader(std::string who, const nlohmann::json& j) : who_(std::move(who)), j_(j) {}
  const std::string& who() const { return who_; }
  [[noreturn]] void Fail(const std::string& field, const std::string& message) const {
    throw std::runtime_error(who_ + ": field " + field + ": " + message);
  }
  [[noreturn]] void Expected(const std::string& field, const std::string& what,
                             const nlohmann::json& v) const {
    Fail(field, "expected " + what + ", got " + JsonKind(v) + " (" + v.dump() + ")");
  }
  bool Has(const char* key) const { return j_.contains(key); }
  const nlohmann::json& At(const char* key) const {
    if (!j_.contains(key)) throw std::runtime_error(who_ + ": missing field " + key);
    return j_.at(key);
  }
  std::string String(const char* key) const {
    const auto& v = At(key);
    if (!v.is_string()) Expected(key, "a string", v);
    return v.get<std::string>();
  }
  // A number (JSON has no inf or nan); `positive`: > 0.
  double Number(const std::string& field, const nlohmann::json& v, bool positive = false) const {
    if (!v.is_number()) Expected(field, "a number", v);
    const double x = v.get<double>();
    if (positive && !(x > 0)) Fail(field, "expected a number > 0, got " + v.dump());
    return x;
  }
  double NumberOr(const char* key, double fallback, bool positive = false) const {
    return Has(key) ? Number(std::string(key), At(key), positive) : fallback;
  }
  std::vector<double> Numbers(const char* key, size_t n, const std::string& what) const {
    const auto& v = At(key);
    if (!v.is_array() || v.size() != n) Expected(key, what, v);
    std::vector<double> out;
    for (size_t i = 0; i < n; ++i)
      out.push_back(Number(std::string(key) + "[" + std::to_string(i) + "]", v[i]));
    return out;
  }

 private:
  std::string who_;
  const nlohmann::json& j_;
};

// The rotation taking the mesh axis that points up ("z", "y", "-x", ...) to the object's +z.
Eigen::Quaterniond UpAxisRotation(const SpecReader& r, const std::string& up) {
  static const std::map<std::string, Vec3> kAxes = {
      {"x", Vec3::UnitX()}, {"+x", Vec3::UnitX()}, {"-x", -Vec3::UnitX()},
      {"y", Vec3::UnitY()}, {"+y", Vec3::UnitY()}, {"-y", -Vec3::UnitY()},
      {"z", Vec3::UnitZ()}, {"+z", Vec3::UnitZ()}, {"-z", -Vec3::UnitZ()}};
  const auto it = kAxes.find(up);
  if (it == kAxes.end())
    r.Fail("up_axis", "expected one of x, y, z, -x, -y, -z (the mesh axis that points up), got \"" +
                          up + "\"");
  if (up == "-z") return Eigen::Quaterniond(Eigen::AngleAxisd(kPi, Vec3::UnitX()));
  return Eigen::Quaterniond::FromTwoVectors(it->second, Vec3::UnitZ());
}

// A held-object task's held part, from the catalog object the spec names (field held, of the same
// task; catalog seed 0): its held body, pose in the gripper, world bodies (a pour's particles),
// the assets they use and the parameters that describe it. Then the task's grasp point and
// bottleneck by the catalog's convention for the task (MakeBottle, MakeToaster, SetPourTarget)
// from the spec's target parameters; a grasp parameter or bottleneck the spec gives is kept.
void TakeHeldPart(const SpecReader& r, ObjectSpec& s) {
  const std::string name = r.String("held");
  const Catalog catalog = Catalog::Procedural(0);
  std::vector<std::string> same_task;
  for (const auto& o : catalog.objects())
    if (o.task == s.task) same_task.push_back(o.name);
  if (!catalog.Contains(name))
    r.Fail("held", "unknown catalog object \"" + name + "\"" + DidYouMean(name, same_task) +
                       "; catalog objects of task " + s.task + ": " + JoinNames(same_task));
  const ObjectSpec& from = catalog.Get(name);
  if (from.task != s.task || from.held_body.empty())
    r.Fail("held", "catalog object " + name + " is of task " + from.task + ", not " + s.task +
                       "; catalog objects of task " + s.task + ": " + JoinNames(same_task));
  s.held_body = from.held_body;
  s.held_in_gripper = from.held_in_gripper;
  s.mjcf_world = from.mjcf_world;
  // The part's assets: the lines naming held_ things (mjcf::Builder writes one per line; the
  // object's own are prefixed object_).
  std::istringstream lines(from.mjcf_assets);
  for (std::string line; std::getline(lines, line);)
    if (line.find("name=\"held_") != std::string::npos) s.mjcf_assets += line + "\n";
  const HeldTaskParams& hp = HeldParams().at(s.task);
  for (const auto& p : hp.of_part) {
    if (s.params.count(p))
      r.Fail("params." + p, "set by the held part (held: " + name + "), not by the spec");
    s.params[p] = from.params.at(p);
  }
  for (const auto& p : hp.of_target)
    if (!s.params.count(p))
      r.Fail("params." + p,
             "missing: task " + s.task + " needs " + JoinNames(hp.of_target) + ", " + hp.target);
  // The part must fit the target: a cap over the neck with at most the catalog's play (a looser
  // cap seats off-centre by more than radial_clearance), a slice into the slot with room.
  const auto P = [&](const char* k) { return s.params.at(k); };
  const auto fits = [&](const ObjectSpec& o) {
    if (s.task == "close_bottle") {
      const double play = o.params.at("cap_inner_radius") - P("neck_radius");
      return play > 0.0005 && play <= kMaxCapPlay;
    }
    if (s.task == "insert_bread")
      return o.params.at("slice_half_thickness") + kMinSlotRoom <= P("slot_half_width") &&
             o.params.at("slice_half_width") + kMinSlotRoom <= P("slot_half_length");
    return true;
  };
  if (!fits(from)) {
    std::vector<std::string> fitting;
    for (const auto& o : catalog.objects())
      if (o.task == s.task && fits(o)) fitting.push_back(o.name);
    const auto m = [](double v) { return mjcf::Num(v) + " m"; };
    const std::string why =
        s.task == "close_bottle"
            ? "the cap of " + name + " (inner radius " + m(P("cap_inner_radius")) +
                  ") needs params.neck_radius from " + m(P("cap_inner_radius") - kMaxCapPlay) +
                  " to " + m(P("cap_inner_radius") - 0.0005) +
                  " (a looser cap seats off-centre), got " + m(P("neck_radius"))
            : "the slice of " + name + " (half thickness " + m(P("slice_half_thickness")) +
                  ", half width " + m(P("slice_half_width")) +
                  ") needs params.slot_half_width >= " +
                  m(P("slice_half_thickness") + kMinSlotRoom) +
                  " and slot_half_length >= " + m(P("slice_half_width") + kMinSlotRoom) + ", got " +
                  m(P("slot_half_width")) + " and " + m(P("slot_half_length"));
    r.Fail("held", why + "; catalog objects whose part fits: " +
                       (fitting.empty() ? std::string("none") : JoinNames(fitting)));
  }
  if (s.task == "pour") s.params.emplace("pour_fraction", 0.6);
  if (s.task == "close_bottle") s.params.emplace("radial_clearance", 0.004);
  if (s.task == "insert_bread") s.params.emplace("insert_depth", 0.06);

  double gx = 0, gz = 0, yaw = 0, width = from.params.at("grasp_width");
  Pose4 bottleneck;
  if (s.task == "pour") {  // the cup's rim above the container's centre; the container untouched
    gz = P("rim_z"), width = 0;
    bottleneck = EndEffectorWithCameraAbove(0, 0, P("rim_z") + kPourBottleneckAbove, 0);
  } else if (s.task == "close_bottle") {  // the cap's lower edge where it sits when seated
    gz = P("neck_top_z") - P("cap_inner_depth");
    bottleneck = CloseBottleBottleneck(P("neck_top_z"));
  } else {  // insert_bread: the slice's centre over the slot's, the slice along the slot
    gx = from.params.at("grasp_x"), gz = P("top_z") + 0.01, yaw = kPi / 2;
    bottleneck = InsertBreadBottleneck(P("top_z"));
  }
  s.params.emplace("grasp_x", gx);
  s.params.emplace("grasp_y", 0.0);
  s.params.emplace("grasp_z", gz);
  s.params.emplace("grasp_yaw", yaw);
  s.params.emplace("grasp_width", width);
  if (r.Has("bottleneck")) {
    const auto b = r.Numbers("bottleneck", 4, "[x, y, z, theta] (4 numbers, object frame, m/rad)");
    bottleneck = {b[0], b[1], b[2], b[3]};
  }
  s.bottleneck_in_object = bottleneck;
  // A bottle being capped and a toaster stand welded to the table, as the catalog's do.
  if (!r.Has("free") && s.task != "pour") s.free_joint = false;
}

// Rewrites every file="..." of an MJCF text read from `source` to an absolute path against
// `source`'s directory, checking that the file exists: the world compiles its MJCF from memory,
// so MuJoCo would resolve a relative path against the working directory.
std::string ResolveFiles(const std::string& text, const std::filesystem::path& source,
                         const SpecReader& r, const std::string& field) {
  static const std::regex kFile("\\bfile=\"([^\"]*)\"");
  const std::filesystem::path dir = std::filesystem::absolute(source).parent_path();
  std::string out;
  auto last = text.cbegin();
  for (auto it = std::sregex_iterator(text.begin(), text.end(), kFile);
       it != std::sregex_iterator(); ++it) {
    const std::string raw = (*it)[1].str();
    const bool absolute = std::filesystem::path(raw).is_absolute();
    const std::filesystem::path p = absolute ? std::filesystem::path(raw) : dir / raw;
    // A path with XML entities in it cannot be checked without unescaping; MuJoCo will say.
    if (raw.find('&') == std::string::npos && !std::filesystem::exists(p))
      r.Fail(field, source.string() + " refers to file \"" + raw + "\", resolved against " +
                        dir.string() + ": not found");
    out.append(last, (*it)[0].first);
    out += "file=\"" + (absolute ? raw : mjcf::XmlAttribute(dir.string()) + "/" + raw) + "\"";
    last = (*it)[0].second;
  }
  out.append(last, text.cend());
  return out;
}

// Triangles of one geom in its own frame (meshes: MuJoCo's compiled vertices and faces;
// primitives: a coarse tessellation, enough to measure widths to a few mm).
std::vector<std::array<Vec3, 3>> GeomTriangles(const mjModel* m, int g) {
  std::vector<std::array<Vec3, 3>> t;
  const mjtNum* sz = m->geom_size + 3 * g;
  auto quad = [&](const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
    t.push_back({a, b, c});
    t.push_back({a, c, d});
  };
  switch (m->geom_type[g]) {
    case mjGEOM_MESH: {
      const int id = m->geom_dataid[g];
      const float* v = m->mesh_vert + 3 * m->mesh_vertadr[id];
      const int* f = m->mesh_face + 3 * m->mesh_faceadr[id];
      auto vert = [&](int k) { return Vec3(v[3 * k], v[3 * k + 1], v[3 * k + 2]); };
      for (int i = 0; i < m->mesh_facenum[id]; ++i)
        t.push_back({vert(f[3 * i]), vert(f[3 * i + 1]), vert(f[3 * i + 2])});
      break;
    }
    case mjGEOM_BOX:
    case mjGEOM_ELLIPSOID:
    case mjGEOM_SPHERE: {
      const Vec3 h =
          m->geom_type[g] == mjGEOM_SPHERE ? Vec3(sz[0], sz[0], sz[0]) : Vec3(sz[0], sz[1], sz[2]);
      auto c = [&](int i) {
        return Vec3((i & 1 ? 1 : -1) * h.x(), (i & 2 ? 1 : -1) * h.y(), (i & 4 ? 1 : -1) * h.z());
      };
      quad(c(0), c(1), c(3), c(2));
      quad(c(4), c(5), c(7), c(6));
      quad(c(0), c(1), c(5), c(4));
      quad(c(2), c(3), c(7), c(6));
      quad(c(0), c(2), c(6), c(4));
      quad(c(1), c(3), c(7), c(5));
      break;
    }
    case mjGEOM_CYLINDER:
    case mjGEOM_CAPSULE: {
      const double r = sz[0], h = sz[1] + (m->geom_type[g] == mjGEOM_CAPSULE ? sz[0] : 0);
      constexpr int n = 24;
      for (int i = 0; i < n; ++i) {
        const double a = 2 * kPi * i / n, b = 2 * kPi * (i + 1) / n;
        const Vec3 p(r * std::cos(a), r * std::sin(a), 0), q(r * std::cos(b), r * std::sin(b), 0);
        const Vec3 up(0, 0, h);
        quad(p - up, q - up, q + up, p + up);
        t.push_back({-up, p - up, q - up});
        t.push_back({up, p + up, q + up});
      }
      break;
    }
    default:
      break;  // planes and height fields: not object parts
  }
  return t;
}

// The collision surface of the compiled object (every colliding geom of the body "object" and
// its descendants), sampled about every 2 mm, in the object frame: one point set per geom.
std::vector<std::vector<Vec3>> ObjectSurface(const World& world) {
  const mjModel* m = world.model();
  const int object = mj_name2id(m, mjOBJ_BODY, kObjectBody);
  std::unique_ptr<mjData, void (*)(mjData*)> d(mj_makeData(m), mj_deleteData);
  mj_kinematics(m, d.get());
  auto frame = [](const mjtNum* pos, const mjtNum* mat) {
    SE3 T = SE3::Identity();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) T.linear()(r, c) = mat[3 * r + c];
    T.translation() = Vec3(pos[0], pos[1], pos[2]);
    return T;
  };
  const SE3 world_to_object = frame(d->xpos + 3 * object, d->xmat + 9 * object).inverse();
  std::vector<std::vector<Vec3>> out;
  for (int g = 0; g < m->ngeom; ++g) {
    int b = m->geom_bodyid[g];
    while (b != 0 && b != object) b = m->body_parentid[b];
    if (b != object || (m->geom_contype[g] == 0 && m->geom_conaffinity[g] == 0)) continue;
    const SE3 T = world_to_object * frame(d->geom_xpos + 3 * g, d->geom_xmat + 9 * g);
    std::vector<Vec3> pts;
    for (const auto& tri : GeomTriangles(m, g)) {
      const Vec3 a = T * tri[0], e1 = T * tri[1] - a, e2 = T * tri[2] - a;
      const int n =
          std::max(1, static_cast<int>(std::ceil(std::max(e1.norm(), e2.norm()) / 0.002)));
      for (int i = 0; i <= n; ++i)
        for (int j = 0; i + j <= n; ++j)
          pts.push_back(a + e1 * (double(i) / n) + e2 * (double(j) / n));
    }
    if (!pts.empty()) out.push_back(std::move(pts));
  }
  return out;
}

// Why a mesh will not collide as it looks, or "" when it will: MuJoCo collides every mesh as
// its convex hull (mesh_graph, built by the compiler), so a concave mesh (a bowl, a mug's
// handle) collides as a solid, and an open one also gets its mass from a wrong volume.
std::string MeshCollisionNote(const mjModel* m, int mesh) {
  const float* v = m->mesh_vert + 3 * m->mesh_vertadr[mesh];
  auto vert = [&](int k) { return Vec3(v[3 * k], v[3 * k + 1], v[3 * k + 2]); };
  auto volume = [&](const int* faces, int n) {
    double six_v = 0;
    for (int i = 0; i < n; ++i)
      six_v += vert(faces[3 * i]).dot(vert(faces[3 * i + 1]).cross(vert(faces[3 * i + 2])));
    return std::abs(six_v) / 6;
  };
  const int* f = m->mesh_face + 3 * m->mesh_faceadr[mesh];
  const int nf = m->mesh_facenum[mesh];
  // Edges by vertex position: MuJoCo's OBJ reader may give each face corner its own vertex.
  using Key = std::array<long long, 3>;
  auto key = [&](int k) {
    const Vec3 p = vert(k) * 1e6;  // micrometres
    return Key{std::llround(p.x()), std::llround(p.y()), std::llround(p.z())};
  };
  std::map<std::pair<Key, Key>, int> edges;
  for (int i = 0; i < nf; ++i)
    for (int e = 0; e < 3; ++e) {
      const Key a = key(f[3 * i + e]), b = key(f[3 * i + (e + 1) % 3]);
      ++edges[{std::min(a, b), std::max(a, b)}];
    }
  const auto open =
      std::count_if(edges.begin(), edges.end(), [](const auto& kv) { return kv.second != 2; });
  if (open > 0)
    return "the mesh is not closed (" + std::to_string(open) +
           " edges not shared by exactly two faces): MuJoCo collides it as its convex hull and "
           "computes its inertia from a wrong volume";
  if (m->mesh_graphadr[mesh] < 0) return "";
  // mesh_graph: numvert, numface, vert_edgeadr[numvert], vert_globalid[numvert],
  // edge_localid[numvert + 3 numface], face_globalid[3 numface] (MuJoCo 2.2's mjCMesh).
  const int* g = m->mesh_graph + m->mesh_graphadr[mesh];
  const int hv = g[0], hf = g[1];
  const double hull = volume(g + 2 + 2 * hv + hv + 3 * hf, hf), own = volume(f, nf);
  if (hull > 0 && own < 0.8 * hull)
    return "the mesh is concave (its volume is " + std::to_string(int(100 * own / hull)) +
           "% of its convex hull's): MuJoCo collides it as the hull, so a cavity or a handle's "
           "opening is solid (docs/objects.md#concave-meshes)";
  return "";
}

std::string Cm(double metres) {
  std::ostringstream s;
  s.precision(3);
  s << metres * 100 << " cm";
  return s.str();
}

// One convex part of a collision decomposition (parts.json of `rarbot sim decompose`).
struct CollisionPart {
  std::filesystem::path file;  // absolute
  double volume = 0;           // in the mesh file's units^3 (only the ratios are used)
};

// The parts of the spec's field collision_parts: a directory (relative to the spec file) with a
// parts.json manifest {"schema": "rarbot.collision_parts", "source", "source_sha256",
// "threshold", "parts": [{"file", "volume"}, ...]} made from the spec's mesh file `mesh`.
std::vector<CollisionPart> ReadCollisionParts(const SpecReader& r, const std::filesystem::path& dir,
                                              const std::filesystem::path& mesh) {
  constexpr const char* kField = "collision_parts";
  const std::string rerun = "rerun `rarbot sim decompose " + r.who() + "`";
  const std::filesystem::path parts_dir = (dir / r.String(kField)).lexically_normal();
  if (!std::filesystem::is_directory(parts_dir))
    r.Fail(kField, "directory not found: " + parts_dir.string() + " (" + rerun + " to make it)");
  const std::filesystem::path manifest = parts_dir / "parts.json";
  if (!std::filesystem::exists(manifest))
    r.Fail(kField, "no parts.json in " + parts_dir.string() + " (" + rerun + ")");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(ReadText(manifest, r.who()));
  } catch (const nlohmann::json::parse_error& e) {
    r.Fail(kField, manifest.string() + ": invalid JSON: " + e.what());
  }
  auto bad = [&](const std::string& what) {
    r.Fail(kField, manifest.string() + ": " + what + " (" + rerun + ")");
  };
  if (!j.is_object()) bad("expected a JSON object at the top level");
  if (!j.contains("schema") || j["schema"] != "rarbot.collision_parts")
    bad("expected \"schema\": \"rarbot.collision_parts\", got " +
        (j.contains("schema") ? j["schema"].dump() : std::string("none")));
  if (!j.contains("source_sha256") || !j["source_sha256"].is_string())
    bad("expected source_sha256, the sha256 of the mesh file the parts were made from");
  std::string mesh_sha;
  try {
    mesh_sha = fileops::Sha256File(mesh);
  } catch (const std::exception& e) {
    r.Fail("mesh", std::string("cannot hash the mesh file: ") + e.what());
  }
  if (j["source_sha256"].get<std::string>() != mesh_sha)
    r.Fail(kField, parts_dir.string() + " (source_sha256 " + j["source_sha256"].get<std::string>() +
                       ", the mesh's " + mesh_sha + ") was made from another version of " +
                       mesh.string() + "; " + rerun);
  if (!j.contains("parts") || !j["parts"].is_array() || j["parts"].empty())
    bad("expected parts, a non-empty array of {\"file\": \"part_000.obj\", \"volume\": V}");
  std::vector<CollisionPart> parts;
  for (size_t i = 0; i < j["parts"].size(); ++i) {
    const auto& e = j["parts"][i];
    const std::string where = "parts[" + std::to_string(i) + "]";
    if (!e.is_object() || !e.contains("file") || !e["file"].is_string() || !e.contains("volume") ||
        !e["volume"].is_number() || !(e["volume"].get<double>() > 0))
      bad(where + ": expected {\"file\": an .obj or .stl file, \"volume\": a number > 0}, got " +
          e.dump());
    CollisionPart p;
    p.file = (parts_dir / e["file"].get<std::string>()).lexically_normal();
    p.volume = e["volume"].get<double>();
    std::string ext = p.file.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (ext != ".obj" && ext != ".stl") bad(where + ": expected an .obj or .stl file");
    if (!std::filesystem::exists(p.file)) bad(where + ": file not found: " + p.file.string());
    parts.push_back(std::move(p));
  }
  return parts;
}

}  // namespace

std::string GraspFitProblem(const ObjectSpec& spec, const std::vector<std::vector<Vec3>>& surface,
                            const GripperFit& gripper) {
  const double gx = spec.params.at("grasp_x"), gy = spec.params.at("grasp_y");
  const double gz = spec.params.at("grasp_z"), yaw = spec.params.at("grasp_yaw");
  const Vec3 u(std::cos(yaw), std::sin(yaw), 0), v(-std::sin(yaw), std::cos(yaw), 0);
  // The pads span the finger length above the fingertips and are 2.4 cm wide (world.cc); a
  // point within 2 mm of that band counts, sampling is every 2 mm.
  constexpr double kBandHalfWidth = 0.012 + 0.002, kPadThickness = 0.012;
  const double h = gripper.max_grasp_width / 2;
  std::vector<std::pair<double, double>> spans;  // per geom: its extent along u in the slab
  for (const auto& pts : surface) {
    double lo = INFINITY, hi = -INFINITY;
    for (const Vec3& p : pts) {
      const Vec3 q = p - Vec3(gx, gy, 0);
      if (p.z() < gz - 0.002 || p.z() > gz + gripper.finger_length ||
          std::abs(q.dot(v)) > kBandHalfWidth)
        continue;
      lo = std::min(lo, q.dot(u)), hi = std::max(hi, q.dot(u));
    }
    if (lo <= hi) spans.emplace_back(lo, hi);
  }
  bool between = false;
  for (const auto& [lo, hi] : spans) {
    if (hi > -h && lo < h) between = true;
    // A part where a descending pad is: the fingers land on it.
    const bool on_pad = (hi > -h - kPadThickness && lo < -h) || (lo < h + kPadThickness && hi > h);
    if (on_pad)
      return "the open fingers (" + Cm(gripper.max_grasp_width) +
             " apart) land on the object: at the grasp height (" + Cm(gz) + " to " +
             Cm(gz + gripper.finger_length) + " above the base) it spans " + Cm(lo) + " to " +
             Cm(hi) + " across the grasp point along the closing axis (grasp_yaw " +
             mjcf::Num(yaw) + " rad): " + Cm(hi - lo) + " wide";
  }
  if (!between)
    return "nothing of the object is between the open fingers at the grasp point (" +
           mjcf::Num(gx) + ", " + mjcf::Num(gy) + ", " + mjcf::Num(gz) +
           ") m: check grasp_x / grasp_y / grasp_z against the mesh";
  return "";
}

std::vector<std::vector<Vec3>> ObjectSurfacePoints(const ObjectSpec& spec) {
  return ObjectSurface(World(spec));
}

ObjectSpec LoadUserObject(const std::filesystem::path& spec_path) {
  const std::string who = spec_path.string();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(ReadText(spec_path, who));
  } catch (const nlohmann::json::parse_error& e) {
    throw std::runtime_error(who + ": invalid JSON: " + e.what());
  }
  if (!j.is_object()) throw std::runtime_error(who + ": expected a JSON object at the top level");
  const SpecReader r(who, j);
  // Names users reach for that the format spells otherwise.
  static const std::map<std::string, std::string> kAliases = {
      {"colour", "rgba"},
      {"color", "rgba"},
      {"symmetry", "rotational_symmetry"},
      {"position", "pos"},
      {"offset", "pos"},
      {"rotation", "quat"},
      {"orientation", "quat"},
      {"unit", "units"},
      {"up", "up_axis"},
      {"weight", "mass"},
      {"file", "mesh"},
      {"grasp", "params.grasp_x/y/z/yaw"},
      {"grasp_z", "params.grasp_z"},
      {"lift_height", "params.lift_height"}};
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::find(kSpecFields.begin(), kSpecFields.end(), it.key()) == kSpecFields.end())
      throw std::runtime_error(who + ": unknown field " + it.key() +
                               (kAliases.count(it.key())
                                    ? " (did you mean " + kAliases.at(it.key()) + "?)"
                                    : DidYouMean(it.key(), kSpecFields)) +
                               "; known fields: " + JoinNames(kSpecFields) + " (docs/objects.md)");

  ObjectSpec s;
  s.name = r.String("name");
  if (s.name.empty()) r.Fail("name", "expected a non-empty string");
  s.object_class = r.String("class");
  // A catalog class gives the task; a new class needs one. A near miss of a catalog class is
  // taken for a typo (a new class named "mugg" would be grouped apart from the mugs).
  std::vector<std::string> classes;
  for (const auto& c : Classes()) classes.push_back(c.name);
  const bool known_class =
      std::find(classes.begin(), classes.end(), s.object_class) != classes.end();
  if (!known_class && !Suggest(s.object_class, classes).empty())
    r.Fail("class", "unknown class \"" + s.object_class + "\"" +
                        DidYouMean(s.object_class, classes) +
                        "; catalog classes: " + JoinNames(classes));
  if (r.Has("task")) {
    s.task = r.String("task");
  } else if (known_class) {
    s.task = TaskOfClass(s.object_class);
  } else {
    r.Fail("task", "missing: class \"" + s.object_class +
                       "\" is not a catalog class, so the spec must give its task (" +
                       JoinNames(kTasks) + ")");
  }
  if (std::find(kTasks.begin(), kTasks.end(), s.task) == kTasks.end())
    r.Fail("task", "unknown task \"" + s.task + "\"" + DidYouMean(s.task, kTasks) +
                       "; expected one of " + JoinNames(kTasks));
  if (kHeldObjectOfTask.count(s.task) && !r.Has("held"))
    r.Fail("held", "missing: task " + s.task + " starts with an object in the gripper (" +
                       kHeldObjectOfTask.at(s.task) +
                       "); give the name of a catalog object of the task whose held part to "
                       "use, e.g. \"held\": \"" +
                       kHeldExample.at(s.task) + "\" (docs/objects.md#held-objects)");
  if (!kHeldObjectOfTask.count(s.task) && r.Has("held"))
    r.Fail("held", "task " + s.task + " starts with an empty gripper; only " +
                       "pour, close_bottle and insert_bread take a held object");
  s.split = r.Has("split") ? r.String("split") : "train";
  if (std::find(kSplits.begin(), kSplits.end(), s.split) == kSplits.end())
    r.Fail("split", "unknown split \"" + s.split + "\"" + DidYouMean(s.split, kSplits) +
                        "; expected one of " + JoinNames(kSplits));
  if (r.Has("free")) {
    if (!r.At("free").is_boolean()) r.Expected("free", "true or false", r.At("free"));
    s.free_joint = r.At("free").get<bool>();
  }
  if (r.Has("rotational_symmetry")) {
    // Compared as a 64-bit integer: a value read into an int would wrap into the range (one
    // above 2^63 reads as negative, also refused).
    const auto& v = r.At("rotational_symmetry");
    const std::string what = "an integer: 0 (continuous), 1 (none, the default) or an order 2.." +
                             std::to_string(kMaxRotationalSymmetry);
    if (!v.is_number_integer() || v.get<std::int64_t>() < 0 ||
        v.get<std::int64_t>() > kMaxRotationalSymmetry)
      r.Expected("rotational_symmetry", what, v);
    s.rotational_symmetry = static_cast<int>(v.get<std::int64_t>());
  }
  if (r.Has("comment") && !r.At("comment").is_string())
    r.Expected("comment", "a string", r.At("comment"));

  // Task parameters: every key known for the task, every value a number.
  if (r.Has("params")) {
    const auto& p = r.At("params");
    if (!p.is_object())
      r.Expected("params", "an object of numbers, e.g. {\"lift_height\": 0.1}", p);
    std::vector<std::string> known = kGraspParams;
    const auto& own = TaskParams().at(s.task);
    known.insert(known.end(), own.begin(), own.end());
    for (auto it = p.begin(); it != p.end(); ++it) {
      const std::string field = "params." + it.key();
      if (std::find(known.begin(), known.end(), it.key()) == known.end()) {
        std::string other;
        for (const auto& [task, names] : TaskParams())
          if (std::find(names.begin(), names.end(), it.key()) != names.end()) other = task;
        r.Fail(field, (other.empty() ? "unknown parameter" + DidYouMean(it.key(), known)
                                     : "a parameter of task " + other + ", not of " + s.task) +
                          "; parameters of task " + s.task + ": " + JoinNames(known));
      }
      s.params[it.key()] = r.Number(field, it.value());
    }
  }
  if (s.task == "grasp") {
    s.params.emplace("lift_height", 0.10);
    s.params.emplace("hold_time", 2.0);
  }
  if (s.task == "unscrew") s.params.emplace("unscrew_angle", kPi);

  // Geometry: a mesh file, or an MJCF body fragment (and its assets). Paths are relative to the
  // spec file's directory.
  const std::filesystem::path dir = std::filesystem::absolute(spec_path).parent_path();
  const bool has_mesh = r.Has("mesh"), has_mjcf = r.Has("mjcf");
  if (has_mesh == has_mjcf)
    throw std::runtime_error(who +
                             ": give exactly one of the fields mesh (an .obj or .stl file) or mjcf "
                             "(an MJCF body fragment file)");
  std::string geometry_field = has_mesh ? "mesh" : "mjcf";
  Vec3 pos(0, 0, 0);
  if (has_mesh) {
    if (r.Has("mjcf_assets"))
      r.Fail("mjcf_assets", "used with mjcf only (a mesh spec's assets are its mesh)");
    const std::filesystem::path mesh = (dir / r.String("mesh")).lexically_normal();
    std::string ext = mesh.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (ext != ".obj" && ext != ".stl")
      r.Fail("mesh", "expected an .obj or .stl file, got " + mesh.string());
    if (!std::filesystem::exists(mesh)) r.Fail("mesh", "file not found: " + mesh.string());
    static const std::map<std::string, double> kUnits = {{"m", 1.0}, {"cm", 0.01}, {"mm", 0.001}};
    const std::string units = r.Has("units") ? r.String("units") : "m";
    if (!kUnits.count(units))
      r.Fail("units",
             "expected one of m, cm, mm (the mesh file's length unit), got \"" + units + "\"");
    const double scale = r.NumberOr("scale", 1.0, true) * kUnits.at(units);
    const double mass = r.NumberOr("mass", 0.2, true);
    Eigen::Vector4d rgba(0.7, 0.7, 0.7, 1);
    if (r.Has("rgba")) {
      const auto c = r.Numbers("rgba", 4, "[r, g, b, a], 4 numbers in [0, 1]");
      for (int i = 0; i < 4; ++i) {
        if (c[i] < 0 || c[i] > 1)
          r.Fail("rgba", "expected [r, g, b, a], 4 numbers in [0, 1], got " + r.At("rgba").dump());
        rgba[i] = c[i];
      }
    }
    // The mesh's pose in the object frame: first its up axis turned to +z, then `quat`, then
    // `pos` (metres).
    Eigen::Quaterniond q = UpAxisRotation(r, r.Has("up_axis") ? r.String("up_axis") : "z");
    if (r.Has("quat")) {
      const auto v = r.Numbers("quat", 4, "[w, x, y, z], a unit quaternion");
      const Eigen::Quaterniond user(v[0], v[1], v[2], v[3]);
      if (!(user.norm() > 1e-9)) r.Fail("quat", "expected a non-zero quaternion [w, x, y, z]");
      q = user.normalized() * q;
    }
    if (r.Has("pos")) {
      const auto v = r.Numbers("pos", 3, "[x, y, z], metres in the object frame");
      pos = Vec3(v[0], v[1], v[2]);
    }
    // MuJoCo uses the mesh's convex hull for contacts; the visual keeps the full mesh. The path
    // is the user's: escaped, so that a quote or an ampersand in it cannot break the MJCF.
    const std::string scale3 = mjcf::Num(scale) + " " + mjcf::Num(scale) + " " + mjcf::Num(scale);
    auto mesh_asset = [&](const std::string& name, const std::filesystem::path& file) {
      return "<mesh name=\"" + name + "\" file=\"" + mjcf::XmlAttribute(file.string()) +
             "\" scale=\"" + scale3 + "\"/>\n";
    };
    s.mjcf_assets = mesh_asset("object_user_mesh", mesh) +
                    "<material name=\"object_user_mat\" rgba=\"" + mjcf::Rgba(rgba) + "\"/>\n";
    std::ostringstream quat;
    quat.precision(9);
    quat << q.w() << " " << q.x() << " " << q.y() << " " << q.z();
    const std::string pose = "pos=\"" + mjcf::Vec(pos) + "\" quat=\"" + quat.str() + "\"";
    if (r.Has("collision_parts")) {
      // A convex decomposition (`rarbot sim decompose`): the mesh only renders (no contacts, no
      // mass), each convex part collides, in geom group 3 (the renderer draws groups 0-2), with
      // the mesh's transform and its share of the mass by volume.
      const auto parts = ReadCollisionParts(r, dir, mesh);
      geometry_field = "mesh / collision_parts";
      double total = 0;
      for (const auto& p : parts) total += p.volume;
      auto precise = [](double x) {  // mjcf::Num's 5 decimals would zero a small part
        std::ostringstream o;
        o.precision(9);
        o << x;
        return o.str();
      };
      s.mjcf_body = "<geom name=\"object_user\" type=\"mesh\" mesh=\"object_user_mesh\" " + pose +
                    " material=\"object_user_mat\" contype=\"0\" conaffinity=\"0\" mass=\"0\"/>\n";
      for (size_t i = 0; i < parts.size(); ++i) {
        const std::string name = "object_user_part" + std::to_string(i);
        s.mjcf_assets += mesh_asset(name, parts[i].file);
        s.mjcf_body += "<geom name=\"" + name + "\" type=\"mesh\" mesh=\"" + name + "\" " + pose +
                       " group=\"3\" mass=\"" + precise(mass * parts[i].volume / total) + "\"/>\n";
      }
    } else {
      s.mjcf_body = "<geom name=\"object_user\" type=\"mesh\" mesh=\"object_user_mesh\" " + pose +
                    " material=\"object_user_mat\" mass=\"" + mjcf::Num(mass) + "\"/>\n";
    }
  } else {
    if (r.Has("collision_parts"))
      r.Fail("collision_parts",
             "used with mesh only: an mjcf fragment gives its own collision geoms (write convex "
             "geoms in the fragment, or use mesh)");
    for (const auto& f : kMeshOnlyFields)
      if (r.Has(f.c_str()))
        r.Fail(f,
               "used with mesh only: an mjcf fragment sets its own sizes, pose, masses and "
               "colours (write them in the fragment, or use mesh)");
    const std::filesystem::path frag = dir / r.String("mjcf");
    if (!std::filesystem::exists(frag)) r.Fail("mjcf", "file not found: " + frag.string());
    s.mjcf_body = PrefixNames(ResolveFiles(ReadText(frag, who), frag, r, "mjcf"), "object_");
    if (r.Has("mjcf_assets")) {
      const std::filesystem::path assets = dir / r.String("mjcf_assets");
      if (!std::filesystem::exists(assets))
        r.Fail("mjcf_assets", "file not found: " + assets.string());
      s.mjcf_assets =
          PrefixNames(ResolveFiles(ReadText(assets, who), assets, r, "mjcf_assets"), "object_");
      geometry_field = "mjcf / mjcf_assets";
    }
  }

  // The grasp point and the bottleneck follow the catalog's convention (SetGrasp): the grasp
  // point is the object-frame point between the fingertips; the bottleneck puts the end-effector
  // kFingerLength + kBottleneckAbove above it with the WRIST CAMERA straight above it (the
  // camera is 7 cm beside the finger line), so the object is centred in the bottleneck view.
  // A spec gives either and gets the other; a grasp parameter it gives is kept.
  const bool has_bottleneck = r.Has("bottleneck");
  if (kHeldObjectOfTask.count(s.task)) {
    TakeHeldPart(r, s);
  } else if (has_bottleneck) {
    const auto b = r.Numbers("bottleneck", 4, "[x, y, z, theta] (4 numbers, object frame, m/rad)");
    s.bottleneck_in_object = {b[0], b[1], b[2], b[3]};
    const Vec3 camera = WristCameraPosition(s.bottleneck_in_object);
    s.params.emplace("grasp_x", camera.x());
    s.params.emplace("grasp_y", camera.y());
    s.params.emplace("grasp_z", std::max(0.008, b[2] - kFingerLength - kBottleneckAbove));
    s.params.emplace("grasp_yaw", b[3]);
  } else {
    if (!s.params.count("grasp_z"))
      throw std::runtime_error(
          who +
          ": missing the grasp point or the bottleneck: give params.grasp_z (and grasp_x, "
          "grasp_y, grasp_yaw where not 0; docs/objects.md#grasp-point-and-bottleneck) or "
          "the field bottleneck");
    s.params.emplace("grasp_x", 0.0);
    s.params.emplace("grasp_y", 0.0);
    s.params.emplace("grasp_yaw", 0.0);
    s.bottleneck_in_object = EndEffectorWithCameraAbove(
        s.params.at("grasp_x"), s.params.at("grasp_y"),
        s.params.at("grasp_z") + kFingerLength + kBottleneckAbove, s.params.at("grasp_yaw"));
  }
  if (s.params.at("grasp_z") < 0) r.Fail("params.grasp_z", "expected >= 0 (the table is z = 0)");

  try {
    ValidateObjectSpec(s);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(who + ": " + e.what());
  }

  // Compiled here, at load: what MuJoCo refuses (a mesh with inconsistent face orientation, a
  // degenerate mesh, a fragment that does not parse) is reported against the spec, not from
  // inside a world of a later command.
  std::unique_ptr<World> world;
  try {
    world = std::make_unique<World>(s);
  } catch (const std::runtime_error& e) {
    r.Fail(geometry_field, std::string("MuJoCo refuses the object: ") + e.what());
  }
  if (s.task == "unscrew") {
    const int jid = mj_name2id(world->model(), mjOBJ_JOINT, "object_cap_hinge");
    if (jid < 0 || world->model()->jnt_type[jid] != mjJNT_HINGE)
      r.Fail(geometry_field,
             "task unscrew turns a hinge joint named cap_hinge (the cap's, "
             "about the bottle's axis); the fragment has none");
  }
  if (has_mesh && !r.Has("collision_parts")) {
    // Not an error (grasping a bowl from outside works with its hull), but said at load; a
    // spec with collision_parts collides as its convex parts instead.
    const std::string note = MeshCollisionNote(
        world->model(), mj_name2id(world->model(), mjOBJ_MESH, "object_user_mesh"));
    if (!note.empty())
      std::cerr << who << ": field mesh: note: " << note << "; run `rarbot sim decompose " << who
                << "` for a convex decomposition\n";
  }
  const auto surface = ObjectSurface(*world);
  if (surface.empty())
    r.Fail(geometry_field, "the object has no colliding geometry (every geom contype 0)");
  double zmin = INFINITY;
  for (const auto& pts : surface)
    for (const Vec3& p : pts) zmin = std::min(zmin, p.z());
  // The object frame's origin is on the table under the base: a mesh centred on its bounding
  // box would start half inside the table and be pushed out of it, or fall off it, at reset.
  if (zmin < -0.002) {
    if (has_mesh)
      r.Fail("pos", "the mesh starts " + Cm(-zmin) + " below the table (its lowest point at z " +
                        mjcf::Num(zmin) +
                        " m in the object frame, whose origin is on the table under the base); "
                        "give \"pos\": [" +
                        mjcf::Num(pos.x()) + ", " + mjcf::Num(pos.y()) + ", " +
                        mjcf::Num(pos.z() - zmin) + "]");
    r.Fail(geometry_field, "the object reaches " + Cm(-zmin) + " below the table (z " +
                               mjcf::Num(zmin) +
                               " m in the object frame, whose origin is on the table under the "
                               "base): raise the fragment's geoms");
  }
  if (s.task == "grasp" || s.task == "unscrew") {
    GripperFit fit;
    fit.max_grasp_width = world->config().gripper.max_opening;
    fit.finger_length = world->config().gripper.finger_length;
    std::string problem = GraspFitProblem(s, surface, fit);
    if (!problem.empty() && has_bottleneck && problem.rfind("nothing", 0) == 0)
      problem +=
          " (the grasp point came from the bottleneck: the end-effector pose whose wrist "
          "camera, 7 cm beside the fingers, is straight above the grasp point; "
          "docs/objects.md#grasp-point-and-bottleneck)";
    if (!problem.empty())
      r.Fail(s.task == "grasp" ? geometry_field + " / params.grasp_*" : "params.grasp_*", problem);
  }
  return s;
}

namespace {
bool LooksLikePath(const std::string& item) {
  return item.find('/') != std::string::npos || item.find('\\') != std::string::npos ||
         (item.size() > 5 && item.compare(item.size() - 5, 5, ".json") == 0) ||
         std::filesystem::is_directory(item);
}
}  // namespace

std::vector<std::string> SplitObjectList(const std::string& comma_separated) {
  std::vector<std::string> out;
  std::stringstream ss(comma_separated);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

std::vector<ObjectSpec> ResolveObjects(const std::vector<std::string>& items,
                                       std::uint64_t catalog_seed) {
  std::optional<Catalog> catalog;
  auto procedural = [&]() -> const Catalog& {
    if (!catalog) catalog = Catalog::Procedural(catalog_seed);
    return *catalog;
  };
  std::vector<ObjectSpec> out;
  std::map<std::string, std::string> source;  // name -> the item that gave it
  auto add = [&](ObjectSpec spec, const std::string& from) {
    const auto [it, fresh] = source.emplace(spec.name, from);
    if (!fresh)
      throw std::invalid_argument("objects: two objects named '" + spec.name + "' (from " +
                                  it->second + " and " + from + ")");
    out.push_back(std::move(spec));
  };
  for (const auto& item : items) {
    if (item.empty()) continue;
    if (item.rfind("split:", 0) == 0) {
      const std::string split = item.substr(6);
      if (split != "all") CheckSplit(split);
      for (const auto& o : procedural().objects())
        if (split == "all" || o.split == split) add(o, item);
    } else if (LooksLikePath(item)) {
      const std::filesystem::path p(item);
      if (std::filesystem::is_directory(p)) {
        std::vector<std::filesystem::path> specs;
        for (const auto& e : std::filesystem::directory_iterator(p))
          if (e.is_regular_file() && e.path().extension() == ".json") specs.push_back(e.path());
        if (specs.empty())
          throw std::invalid_argument("objects: directory " + item + " holds no .json spec");
        std::sort(specs.begin(), specs.end());
        for (const auto& f : specs) add(LoadUserObject(f), f.string());
      } else {
        if (!std::filesystem::exists(p))
          throw std::invalid_argument("objects: no such spec file or directory: " + item);
        add(LoadUserObject(p), item);
      }
    } else {
      if (!procedural().Contains(item))
        throw std::invalid_argument(
            "unknown object '" + item + "': not a catalog object (closest: " +
            JoinNames(ClosestNames(item, procedural().Names(), 5)) +
            "; `rarbot sim catalog` lists them), split:NAME, a spec .json or a directory of "
            "specs");
      add(procedural().Get(item), item);
    }
  }
  if (out.empty()) throw std::invalid_argument("objects: the selection is empty");
  return out;
}

}  // namespace rarbot::sim
