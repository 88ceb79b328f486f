// Simple object specs the sim tests build their scenes from (independent of the catalog).
#pragma once

#include <string>

#include "rarbot/sim/object_spec.h"

namespace rarbot::sim::testing {

// A free box, 5 cm square, `height` tall, 0.15 kg (graspable by the parallel-jaw gripper).
inline ObjectSpec TestBox(double height = 0.08) {
  ObjectSpec s;
  s.name = "test_box";
  s.object_class = "box";
  s.task = "grasp";
  s.split = "train";
  const std::string h = std::to_string(height / 2);
  s.mjcf_body = "<geom name=\"object_geom\" type=\"box\" size=\"0.025 0.025 " + h +
                "\" pos=\"0 0 " + h + "\" mass=\"0.15\" rgba=\"0.8 0.2 0.2 1\"/>";
  s.bottleneck_in_object = {0.0, 0.0, height + 0.15, 0.0};
  return s;
}

// A free cylinder (a can): radius 3 cm, 12 cm tall, 0.35 kg.
inline ObjectSpec TestCan() {
  ObjectSpec s;
  s.name = "test_can";
  s.object_class = "can";
  s.task = "grasp";
  s.split = "train";
  s.mjcf_body =
      "<geom name=\"object_geom\" type=\"cylinder\" size=\"0.03 0.06\" pos=\"0 0 0.06\" "
      "mass=\"0.35\" "
      "rgba=\"0.2 0.4 0.8 1\"/>";
  return s;
}

// The empty scene: table, floor, gripper.
inline ObjectSpec EmptyScene() {
  ObjectSpec s;
  s.name = "empty";
  return s;
}

}  // namespace rarbot::sim::testing
