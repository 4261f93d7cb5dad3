// The ODE world of one episode: the table and furniture as static geoms, the JACO arm as six
// dynamic links on hinge joints driven by velocity servos under gravity, a three-finger hand,
// and the task objects. Collision uses primitives only (boxes, cylinders, capsules, a plane).
//
// Grasping is by contact and friction. A grasp-fix joint (hand <-> object) engages only while
// a real grasp holds: the thumb and an opposing finger both touch the object, their contact
// normals lie inside the friction cone of the line between the contacts (antipodal), for
// kGraspSettleSteps; it releases when the hand opens, when the opposing contacts are lost, or
// when the load on it exceeds what friction at the finger pads can carry.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "sim/episode.h"
#include "sim/kinematics.h"

namespace h2r::sim {

class World final {
 public:
  static constexpr int kFingers = 3;  // 0 is the thumb (+y of the tool frame)
  static constexpr int kGraspSettleSteps = 15;

  World(const Layout& layout, const ArmJoints& q0);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  // Servo targets: each joint's motor velocity is qd_des + gain * (q_des - q).
  void SetArmTarget(const ArmJoints& q_des, const ArmJoints& qd_des);
  void SetGripperClosed(bool closed);
  // The finger angle the hand opens to (rad, HandGeometry::kOpenAngle = widest): a narrower
  // pre-shape for objects that stand close to others.
  void SetOpenAngle(double angle) { open_angle_ = angle; }
  bool gripper_closed() const { return gripper_closed_; }
  // Collides, updates the grasp, and integrates dt seconds.
  void Step(double dt);

  ArmJoints q() const { return q_; }
  ArmJoints qd() const;
  ArmJoints effort() const;
  std::array<double, kFingers> finger_angles() const;
  double finger_velocity(int finger) const;
  // 1 = fully open, 0 = fully closed.
  double gripper_opening() const;
  Eigen::Isometry3d Tcp() const;

  int num_objects() const { return static_cast<int>(objects_.size()); }
  Eigen::Isometry3d ObjectPose(int k) const;
  Eigen::Vector3d ObjectVelocity(int k) const;
  // Index of the object held by the grasp-fix joint, or -1.
  int held() const { return held_; }
  bool ever_grasped(int k) const { return objects_[k].ever_grasped; }
  bool slipped(int k) const { return objects_[k].slipped; }
  bool grasp_attempted(int k) const { return objects_[k].attempted; }
  // Contacts of an arm link (not the hand) with the furniture or an object, with depth.
  int link_collisions() const { return link_collisions_; }
  std::string last_collision() const { return last_collision_; }
  bool numerically_sane() const;

  // Every body to draw: furniture, robot links, fingers, objects (poses now).
  void AppendBodies(std::vector<BodyState>* bodies) const;

 private:
  struct Ode;
  struct Object {
    std::string id;
    std::string mesh;
    Rgba color;
    uint16_t label = 0;
    double radius = 0, height = 0;
    bool gear = false;
    void* body = nullptr;  // dBodyID
    bool ever_grasped = false, slipped = false, attempted = false;
    int stable_steps = 0;
  };
  struct FingerContact {
    int count = 0;
    Eigen::Vector3d position = Eigen::Vector3d::Zero();
    Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // out of the object
  };
  struct StaticBody {
    std::string name, mesh;
    Rgba color;
    uint16_t label = 0;
    Eigen::Isometry3d pose;
  };

  void BuildFurniture(const Layout& layout);
  void BuildArm(const ArmJoints& q0);
  void BuildObjects(const Layout& layout);
  static void NearCallback(void* data, void* g1, void* g2);
  void Collide(void* g1, void* g2);
  void UpdateGrasp();
  void ReadJoints();
  bool Antipodal(int k) const;
  void Release(bool slipped);

  std::unique_ptr<Ode> ode_;
  std::vector<Object> objects_;
  std::vector<StaticBody> statics_;
  std::array<void*, kArmDof> links_{};                    // dBodyID
  std::array<void*, kArmDof> hinges_{};                   // dJointID
  std::array<void*, kFingers> fingers_{};                 // dBodyID
  std::array<void*, kFingers> finger_hinges_{};           // dJointID
  std::array<Eigen::Isometry3d, kArmDof> link_in_frame_;  // body pose in its DH frame
  ArmJoints q_ = ArmJoints::Zero();
  ArmJoints q0_ = ArmJoints::Zero();
  std::array<double, kArmDof> last_angle_{};
  ArmJoints q_des_ = ArmJoints::Zero(), qd_des_ = ArmJoints::Zero();
  bool gripper_closed_ = false;
  double open_angle_ = -0.35;
  int held_ = -1;
  void* fix_ = nullptr;  // dJointID
  int lost_steps_ = 0, overload_steps_ = 0;
  int link_collisions_ = 0;
  std::string last_collision_;
  std::vector<std::array<FingerContact, kFingers>> contacts_;  // per object, per finger
};

}  // namespace h2r::sim
