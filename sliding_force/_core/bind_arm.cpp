// The arm: a Pinocchio model, its task frame and task axes.
#include "bind.hpp"

namespace sf::py {

void bind_arm(nb::module_& m) {
  nb::class_<ArmHandle>(m, "Arm", "A Pinocchio model (from pin.Model.saveToString), its task frame and task axes.")
      .def_prop_ro("nq", [](const ArmHandle& a) { return a.info.nq; })
      .def_prop_ro("nv", [](const ArmHandle& a) { return a.info.nv; })
      .def_prop_ro("m", [](const ArmHandle& a) { return a.info.m; });
  m.def(
      "arm",
      [](const std::string& serialized, int frame_id, const std::vector<int>& rows) {
        auto arm = sf::make_arm(serialized, frame_id, rows);
        return ArmHandle{arm, sf::arm_info(*arm)};
      },
      "model"_a, "frame_id"_a, "rows"_a);
  m.def(
      "arm_with_placements",
      [](const ArmHandle& base, const Mat& joint_placements, const Mat& frame_placements) {
        auto arm = sf::arm_with_placements(*base.arm, joint_placements, frame_placements);
        return ArmHandle{arm, sf::arm_info(*arm)};
      },
      "base"_a, "joint_placements"_a, "frame_placements"_a,
      "The arm of base's model with these joint and frame placements (stacked 4 x 4 homogeneous matrices, "
      "(4 njoints, 4) and (4 nframes, 4)), its task frame and axes: an estimate without a model's parse.");

}

}  // namespace sf::py
