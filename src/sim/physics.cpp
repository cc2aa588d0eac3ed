// Bullet world: static solids as separate collision objects, the robot as one compound rigid
// body with planar motion factors. See physics.hpp for the drive model.
#include "whereami/sim/physics.hpp"

#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace whereami::sim {
namespace {

constexpr int kStaticGroup = 1 << 1;
constexpr int kRobotGroup = 1 << 2;

btTransform planar(const geometry::Pose2& p) {
  return btTransform(btQuaternion(btVector3(0, 0, 1), p.yaw), btVector3(p.x, p.y, 0));
}

btTransform toBt(const Eigen::Isometry3d& t) {
  const Eigen::Quaterniond q(t.rotation());
  return btTransform(btQuaternion(q.x(), q.y(), q.z(), q.w()),
                     btVector3(t.translation().x(), t.translation().y(), t.translation().z()));
}

}  // namespace

struct Physics::Impl {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world{&dispatcher, &broadphase, &solver, &config};
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btCollisionObject>> statics;
  std::vector<std::string> static_names;
  /// The moving solids: which static, its loop, speed, height of its centre, how far along.
  struct Moving {
    btCollisionObject* object;
    std::vector<Eigen::Vector2d> path;
    double speed, z, travelled = 0.0;
  };
  std::vector<Moving> moving;
  std::unique_ptr<btCompoundShape> robot_shape;
  std::unique_ptr<btDefaultMotionState> robot_state;
  std::unique_ptr<btRigidBody> robot;

  ~Impl() {
    if (robot) world.removeRigidBody(robot.get());
    for (auto& o : statics) world.removeCollisionObject(o.get());
  }

  /// Whether a static solid's bounding box comes within `distance` of the robot's.
  bool nearStatic(double distance) {
    btVector3 lo, hi;
    robot->getCollisionShape()->getAabb(robot->getWorldTransform(), lo, hi);
    const btVector3 grow(distance, distance, distance);
    struct AnyStatic : btBroadphaseAabbCallback {
      bool found = false;
      bool process(const btBroadphaseProxy* proxy) override {
        found = found || (proxy->m_collisionFilterGroup & kStaticGroup) != 0;
        return !found;
      }
    } cb;
    broadphase.aabbTest(lo - grow, hi + grow, cb);
    return cb.found;
  }
};

void validate(const PhysicsParams& p) {
  if (!(p.max_step_travel > 0.0 && p.max_step_travel <= 0.01))
    throw std::invalid_argument("physics max_step_travel must be in (0, 0.01] m");
}

Physics::Physics(const Scene& scene, const RobotModel& robot, const PhysicsParams& params)
    : impl_(std::make_unique<Impl>()), axle_in_base_(robot.axle_centre_in_base), params_(params) {
  validate(params_);
  auto& w = impl_->world;
  w.setGravity(btVector3(0, 0, 0));
  w.getSolverInfo().m_splitImpulse = 1;  // push out of penetration without adding energy

  for (std::size_t i = 0; i < scene.solids.size(); ++i) {
    const Solid& s = scene.solids[i];
    std::unique_ptr<btCollisionShape> shape;
    const btVector3 half(s.size.x() / 2, s.size.y() / 2, s.size.z() / 2);
    if (s.shape == SolidShape::kBox) {
      shape = std::make_unique<btBoxShape>(half);
    } else {
      shape = std::make_unique<btCylinderShapeZ>(half);
    }
    shape->setMargin(params.collision_margin);
    auto obj = std::make_unique<btCollisionObject>();
    obj->setCollisionShape(shape.get());
    obj->setWorldTransform(toBt(s.pose));
    obj->setFriction(params.wall_friction);
    obj->setRestitution(0.0);
    obj->setUserIndex(static_cast<int>(i));
    // Statics collide with the robot only: the merged map boxes touch one another, and Bullet
    // would otherwise run box-box collisions between all of them in every step.
    w.addCollisionObject(obj.get(), kStaticGroup, kRobotGroup);
    // A fixed solid never moves (a reset rebuilds the world): its bounding box is computed
    // once, here. A moving one's is refreshed at every step (moveSolids).
    obj->setActivationState(ISLAND_SLEEPING);
    if (!s.path.empty()) {
      impl_->moving.push_back({obj.get(), s.path, s.speed, s.pose.translation().z()});
    }
    impl_->static_names.push_back(s.name);
    impl_->shapes.push_back(std::move(shape));
    impl_->statics.push_back(std::move(obj));
  }

  impl_->robot_shape = std::make_unique<btCompoundShape>();
  for (const CollisionPart& part : robot.collision) {
    std::unique_ptr<btCollisionShape> shape;
    const btVector3 half(part.size.x() / 2, part.size.y() / 2, part.size.z() / 2);
    switch (part.type) {
      case CollisionPart::Type::kBox:
        shape = std::make_unique<btBoxShape>(half);
        break;
      case CollisionPart::Type::kCylinder:
        shape = std::make_unique<btCylinderShapeZ>(half);
        break;
      case CollisionPart::Type::kSphere:
        shape = std::make_unique<btSphereShape>(part.size.x() / 2);
        break;
    }
    if (part.type != CollisionPart::Type::kSphere) shape->setMargin(params.collision_margin);
    // A bounding sphere of the part (box and cylinder: half the diagonal of their extents).
    const double radius =
        part.type == CollisionPart::Type::kSphere ? part.size.x() / 2 : part.size.norm() / 2;
    reach_ = std::max(reach_, part.pose_in_base.translation().norm() + radius);
    impl_->robot_shape->addChildShape(toBt(part.pose_in_base), shape.get());
    impl_->shapes.push_back(std::move(shape));
  }
  // Planar body: only mass and yaw inertia matter (the other axes are locked).
  const btVector3 inertia(robot.yaw_inertia, robot.yaw_inertia, robot.yaw_inertia);
  impl_->robot_state = std::make_unique<btDefaultMotionState>(btTransform::getIdentity());
  btRigidBody::btRigidBodyConstructionInfo info(robot.mass, impl_->robot_state.get(),
                                                impl_->robot_shape.get(), inertia);
  info.m_friction = params.wall_friction;
  info.m_restitution = 0.0;
  info.m_linearDamping = 0.0;
  info.m_angularDamping = 0.0;
  impl_->robot = std::make_unique<btRigidBody>(info);
  impl_->robot->setLinearFactor(btVector3(1, 1, 0));
  impl_->robot->setAngularFactor(btVector3(0, 0, 1));
  impl_->robot->setActivationState(DISABLE_DEACTIVATION);
  w.addRigidBody(impl_->robot.get(), kRobotGroup, kStaticGroup);
  // Only active objects (the robot) get their bounding boxes refreshed in each (sub-)step.
  w.setForceUpdateAllAabbs(false);
}

Physics::~Physics() = default;

void Physics::setPose(const geometry::Pose2& p) {
  const btTransform t = planar(p);
  auto& body = *impl_->robot;
  body.setWorldTransform(t);
  body.setInterpolationWorldTransform(t);
  impl_->robot_state->setWorldTransform(t);
  body.setLinearVelocity(btVector3(0, 0, 0));
  body.setAngularVelocity(btVector3(0, 0, 0));
  body.clearForces();
  in_contact_ = false;
  contact_with_.clear();
}

geometry::Pose2 Physics::pose() const {
  const btTransform& t = impl_->robot->getWorldTransform();
  btScalar yaw, pitch, roll;
  t.getBasis().getEulerZYX(yaw, pitch, roll);
  return {t.getOrigin().x(), t.getOrigin().y(), geometry::normalizeAngle(yaw)};
}

Eigen::Vector3d Physics::velocity() const {
  const btVector3 v = impl_->robot->getLinearVelocity();
  return {v.x(), v.y(), impl_->robot->getAngularVelocity().z()};
}

void Physics::step(double v, double w, double dt) {
  in_contact_ = false;
  contact_with_.clear();
  // The fastest point of the body moves at most |v_origin| + |w| reach (see subStep).
  const double v_origin = std::hypot(v + w * axle_in_base_.y(), w * axle_in_base_.x());
  const double travel = (v_origin + std::abs(w) * reach_) * dt;
  int n = 1;
  if (travel > params_.max_step_travel && impl_->nearStatic(travel)) {
    n = static_cast<int>(std::ceil(travel / params_.max_step_travel));
  }
  for (int i = 0; i < n; ++i) subStep(v, w, dt / n);
}

void Physics::subStep(double v, double w, double dt) {
  const geometry::Pose2 p = pose();
  // Velocity of the base origin for a body turning about the axle centre a:
  // v_origin = v_axle + w z x (origin - a), in the body frame.
  const double vx_body = v + w * axle_in_base_.y();
  const double vy_body = -w * axle_in_base_.x();
  // Mid-step heading: second-order accurate along the arc (Bullet moves the origin linearly).
  const double mid = p.yaw + 0.5 * w * dt;
  const double c = std::cos(mid), s = std::sin(mid);
  auto& body = *impl_->robot;
  body.setLinearVelocity(btVector3(c * vx_body - s * vy_body, s * vx_body + c * vy_body, 0));
  body.setAngularVelocity(btVector3(0, 0, w));
  impl_->world.stepSimulation(dt, 0);
  updateContact();
}

void Physics::updateContact() {
  if (in_contact_) return;  // the first contact of the step names the solid
  auto& d = impl_->dispatcher;
  for (int i = 0; i < d.getNumManifolds(); ++i) {
    const btPersistentManifold* m = d.getManifoldByIndexInternal(i);
    const btCollisionObject* a = m->getBody0();
    const btCollisionObject* b = m->getBody1();
    if (a != impl_->robot.get() && b != impl_->robot.get()) continue;
    for (int k = 0; k < m->getNumContacts(); ++k) {
      if (m->getContactPoint(k).getDistance() < params_.contact_distance) {
        const btCollisionObject* other = a == impl_->robot.get() ? b : a;
        in_contact_ = true;
        const int idx = other->getUserIndex();
        if (idx >= 0 && idx < static_cast<int>(impl_->static_names.size()))
          contact_with_ = impl_->static_names[idx];
        break;
      }
    }
    if (in_contact_) break;
  }
}

std::optional<std::string> Physics::overlap(const geometry::Pose2& p) const {
  // A stand-in for the robot (same shape, at `p`), tested against the statics only.
  btCollisionObject probe;
  probe.setCollisionShape(impl_->robot_shape.get());
  probe.setWorldTransform(planar(p));
  struct FirstOverlap : btCollisionWorld::ContactResultCallback {
    const btCollisionObject* probe = nullptr;
    double depth = 0.0;
    const btCollisionObject* solid = nullptr;
    btScalar addSingleResult(btManifoldPoint& cp, const btCollisionObjectWrapper* a, int, int,
                             const btCollisionObjectWrapper* b, int, int) override {
      if (!solid && cp.getDistance() < -depth) {
        solid =
            a->getCollisionObject() == probe ? b->getCollisionObject() : a->getCollisionObject();
      }
      return 0;
    }
  } cb;
  cb.probe = &probe;
  cb.depth = params_.max_step_travel;
  cb.m_collisionFilterGroup = kRobotGroup;
  cb.m_collisionFilterMask = kStaticGroup;
  impl_->world.contactTest(&probe, cb);
  if (!cb.solid) return std::nullopt;
  const int idx = cb.solid->getUserIndex();
  if (idx >= 0 && idx < static_cast<int>(impl_->static_names.size()))
    return impl_->static_names[idx];
  return std::string();
}

namespace {

// Narrows [t0, t1] to the fractions of the segment o + t d with -h <= coordinate <= h along
// one axis (o, d that axis's components); false when none is left.
bool slab(double o, double d, double h, double* t0, double* t1) {
  if (std::abs(d) < 1e-300) return o >= -h && o <= h;
  double a = (-h - o) / d, b = (h - o) / d;
  if (a > b) std::swap(a, b);
  *t0 = std::max(*t0, a);
  *t1 = std::min(*t1, b);
  return *t0 <= *t1;
}

// Entry fraction in [0, 1] of the segment o + t d into the box |p_i| <= h_i, or +inf. A
// segment that starts inside does not hit it (as Bullet's ray test).
double rayBox(const btVector3& o, const btVector3& d, const btVector3& h) {
  if (std::abs(o.x()) <= h.x() && std::abs(o.y()) <= h.y() && std::abs(o.z()) <= h.z()) {
    return INFINITY;
  }
  double t0 = 0.0, t1 = 1.0;
  for (int i = 0; i < 3; ++i) {
    if (!slab(o[i], d[i], h[i], &t0, &t1)) return INFINITY;
  }
  return t0;
}

// The same for the cylinder x^2 + y^2 <= r^2, |z| <= hz.
double rayCylinderZ(const btVector3& o, const btVector3& d, double r, double hz) {
  if (std::abs(o.z()) <= hz && o.x() * o.x() + o.y() * o.y() <= r * r) return INFINITY;
  double t0 = 0.0, t1 = 1.0;
  if (!slab(o.z(), d.z(), hz, &t0, &t1)) return INFINITY;
  const double A = d.x() * d.x() + d.y() * d.y();
  const double B = o.x() * d.x() + o.y() * d.y();
  const double C = o.x() * o.x() + o.y() * o.y() - r * r;
  if (A < 1e-300) {
    if (C > 0.0) return INFINITY;
  } else {
    const double disc = B * B - A * C;
    if (disc < 0.0) return INFINITY;
    const double q = std::sqrt(disc);
    t0 = std::max(t0, (-B - q) / A);
    t1 = std::min(t1, (-B + q) / A);
  }
  return t0 <= t1 ? t0 : INFINITY;
}

// Bullet's broadphase walks the bounding-box tree along the ray; each static solid it meets
// is tested exactly (boxes and z-cylinders, the only shapes the scene has), which is much
// cheaper than Bullet's general convex ray cast, and gives the same answer.
struct ClosestStatic : btBroadphaseRayCallback {
  ClosestStatic(const btVector3& from, const btVector3& to) : from_(from), delta_(to - from) {
    const double length = delta_.length();
    const btVector3 dir = length > 0.0 ? delta_ / length : btVector3(1, 0, 0);
    m_rayDirectionInverse = btVector3(dir.x() == 0.0 ? BT_LARGE_FLOAT : 1.0 / dir.x(),
                                      dir.y() == 0.0 ? BT_LARGE_FLOAT : 1.0 / dir.y(),
                                      dir.z() == 0.0 ? BT_LARGE_FLOAT : 1.0 / dir.z());
    m_signs[0] = m_rayDirectionInverse[0] < 0.0;
    m_signs[1] = m_rayDirectionInverse[1] < 0.0;
    m_signs[2] = m_rayDirectionInverse[2] < 0.0;
    m_lambda_max = length;
    length_ = length;
  }

  bool process(const btBroadphaseProxy* proxy) override {
    if (!(proxy->m_collisionFilterGroup & kStaticGroup)) return true;
    const auto* obj = static_cast<const btCollisionObject*>(proxy->m_clientObject);
    const btTransform inv = obj->getWorldTransform().inverse();
    const btVector3 o = inv * from_;
    const btVector3 d = inv.getBasis() * delta_;
    const btCollisionShape* shape = obj->getCollisionShape();
    double t = INFINITY;
    if (shape->getShapeType() == BOX_SHAPE_PROXYTYPE) {
      t = rayBox(o, d, static_cast<const btBoxShape*>(shape)->getHalfExtentsWithMargin());
    } else if (shape->getShapeType() == CYLINDER_SHAPE_PROXYTYPE) {
      const btVector3 h = static_cast<const btCylinderShape*>(shape)->getHalfExtentsWithMargin();
      t = rayCylinderZ(o, d, h.x(), h.z());
    } else {  // any other shape: Bullet's general test
      btCollisionWorld::ClosestRayResultCallback one(from_, from_ + delta_);
      btTransform a, b;
      a.setIdentity();
      b.setIdentity();
      a.setOrigin(from_);
      b.setOrigin(from_ + delta_);
      btCollisionWorld::rayTestSingle(a, b, const_cast<btCollisionObject*>(obj), shape,
                                      obj->getWorldTransform(), one);
      if (one.hasHit()) t = one.m_closestHitFraction;
    }
    if (t < fraction) {
      fraction = t;
      m_lambda_max = t * length_;  // prune the rest of the tree beyond this hit
    }
    return true;
  }

  double fraction = INFINITY;

 private:
  btVector3 from_, delta_;
  double length_ = 0.0;
};

}  // namespace

void Physics::moveSolids(double dt) {
  if (impl_->moving.empty() || !(dt > 0.0)) return;
  btVector3 rlo, rhi;
  impl_->robot->getCollisionShape()->getAabb(impl_->robot->getWorldTransform(), rlo, rhi);
  const btVector3 keep(kPersonalSpace, kPersonalSpace, 0.0);
  rlo -= keep;
  rhi += keep;
  for (auto& m : impl_->moving) {
    const double along = m.travelled + m.speed * dt;
    const Eigen::Vector2d p = pointOnLoop(m.path, along);
    btTransform t = m.object->getWorldTransform();
    t.setOrigin(btVector3(p.x(), p.y(), m.z));
    btVector3 lo, hi;
    m.object->getCollisionShape()->getAabb(t, lo, hi);
    // A person stops rather than walk into the robot, and walks on once it is out of the way.
    const bool into_robot = lo.x() <= rhi.x() && hi.x() >= rlo.x() && lo.y() <= rhi.y() &&
                            hi.y() >= rlo.y();
    if (into_robot) continue;
    m.travelled = along;
    m.object->setWorldTransform(t);
    impl_->world.updateSingleAabb(m.object);
  }
}

std::size_t Physics::movingSolids() const { return impl_->moving.size(); }

double Physics::rayCast(const Eigen::Vector3d& from, const Eigen::Vector3d& to) const {
  const btVector3 f(from.x(), from.y(), from.z()), t(to.x(), to.y(), to.z());
  ClosestStatic cb(f, t);
  impl_->world.getBroadphase()->rayTest(f, t, cb);
  return std::isfinite(cb.fraction) ? cb.fraction : 2.0;
}

double Physics::rayCastBullet(const Eigen::Vector3d& from, const Eigen::Vector3d& to) const {
  const btVector3 f(from.x(), from.y(), from.z()), t(to.x(), to.y(), to.z());
  btCollisionWorld::ClosestRayResultCallback cb(f, t);
  cb.m_collisionFilterGroup = kRobotGroup;
  cb.m_collisionFilterMask = kStaticGroup;
  impl_->world.rayTest(f, t, cb);
  return cb.hasHit() ? cb.m_closestHitFraction : 2.0;
}

}  // namespace whereami::sim
