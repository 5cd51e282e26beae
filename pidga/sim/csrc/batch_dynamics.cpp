// pidga's native batch dynamics: Pinocchio's own ABA and gravity over the rows of a batch,
// behind a plain C interface that the compiled step loop calls once per time step, without
// the Python interpreter and without its lock.
//
// The model is rebuilt from plain arrays (joint kinds, axes, placements, inertias, armature,
// gravity) that pidga.native reads off the pinocchio.Model. The algorithms are the explicit
// instantiations in the installed libpinocchio_default (PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION),
// called with the convention pin.abaInParallel uses (WORLD), so the numbers are Pinocchio's to
// the last bit; pidga.native checks that on every new model before it uses one.
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include <chrono>
#include <cstdint>
#include <new>
#include <string>
#include <thread>

namespace {

namespace pin = pinocchio;
typedef Eigen::Ref<const Eigen::VectorXd> ConstRef;

// One model and the one Data a single thread needs to run it row after row.
struct Batch {
  pin::Model model;
  pin::Data data;
  Eigen::VectorXd zeros;
};

bool add_joint(pin::Model& m, int64_t parent, int64_t kind, const double* axis, const pin::SE3& placement,
               const std::string& name, pin::JointIndex& id) {
  const Eigen::Vector3d ax(axis[0], axis[1], axis[2]);
  const pin::JointIndex p = static_cast<pin::JointIndex>(parent);
  switch (kind) {
    case 0: id = m.addJoint(p, pin::JointModelRX(), placement, name); return true;
    case 1: id = m.addJoint(p, pin::JointModelRY(), placement, name); return true;
    case 2: id = m.addJoint(p, pin::JointModelRZ(), placement, name); return true;
    case 3: id = m.addJoint(p, pin::JointModelPX(), placement, name); return true;
    case 4: id = m.addJoint(p, pin::JointModelPY(), placement, name); return true;
    case 5: id = m.addJoint(p, pin::JointModelPZ(), placement, name); return true;
    case 6: id = m.addJoint(p, pin::JointModelRUBX(), placement, name); return true;
    case 7: id = m.addJoint(p, pin::JointModelRUBY(), placement, name); return true;
    case 8: id = m.addJoint(p, pin::JointModelRUBZ(), placement, name); return true;
    case 9: id = m.addJoint(p, pin::JointModelRevoluteUnaligned(ax), placement, name); return true;
    case 10: id = m.addJoint(p, pin::JointModelPrismaticUnaligned(ax), placement, name); return true;
    case 11: id = m.addJoint(p, pin::JointModelRevoluteUnboundedUnaligned(ax), placement, name); return true;
    default: return false;
  }
}

}  // namespace

extern "C" {

// A new model of `joints` joints, or null when a kind is unknown or allocation fails.
// Per joint i: parents[i] (0 is the universe), kinds[i] (0-2 RX RY RZ, 3-5 PX PY PZ, 6-8 RUBX
// RUBY RUBZ, 9 revolute, 10 prismatic, 11 unbounded revolute about axes[3i:3i+3]),
// placements[12i:12i+12] (rotation row by row, then translation), inertias[10i:10i+10] (mass,
// centre of mass, then the rotational inertia about it: xx xy yy xz yz zz); armature[nv];
// gravity[3].
void* pidga_batch_new(int64_t joints, const int64_t* parents, const int64_t* kinds, const double* axes,
                      const double* placements, const double* inertias, const double* armature,
                      const double* gravity) {
  Batch* b = new (std::nothrow) Batch();
  if (b == nullptr) return nullptr;
  try {
    pin::Model& m = b->model;
    for (int64_t i = 0; i < joints; ++i) {
      const double* P = placements + 12 * i;
      Eigen::Matrix3d R;
      R << P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], P[8];
      const pin::SE3 placement(R, Eigen::Vector3d(P[9], P[10], P[11]));
      pin::JointIndex id = 0;
      if (!add_joint(m, parents[i], kinds[i], axes + 3 * i, placement, "joint" + std::to_string(i), id)) {
        delete b;
        return nullptr;
      }
      const double* I = inertias + 10 * i;
      const pin::Symmetric3 rotational(I[4], I[5], I[6], I[7], I[8], I[9]);
      m.inertias[id] = pin::Inertia(I[0], Eigen::Vector3d(I[1], I[2], I[3]), rotational);
    }
    for (int k = 0; k < m.nv; ++k) m.armature[k] = armature[k];
    m.gravity.linear(Eigen::Vector3d(gravity[0], gravity[1], gravity[2]));
    b->data = pin::Data(m);
    b->zeros = Eigen::VectorXd::Zero(m.nv);
  } catch (...) {
    delete b;
    return nullptr;
  }
  return b;
}

void pidga_batch_free(void* handle) { delete static_cast<Batch*>(handle); }

int64_t pidga_batch_nq(void* handle) { return static_cast<Batch*>(handle)->model.nq; }

int64_t pidga_batch_nv(void* handle) { return static_cast<Batch*>(handle)->model.nv; }

// a = ABA(q, v, tau) for `rows` C-ordered rows: q (rows, nq), v, tau, a (rows, nv).
void pidga_batch_aba(void* handle, int64_t rows, const double* q, const double* v, const double* tau, double* a) {
  Batch* b = static_cast<Batch*>(handle);
  const pin::Model& m = b->model;
  const int64_t nq = m.nq, nv = m.nv;
  for (int64_t r = 0; r < rows; ++r) {
    const Eigen::Map<const Eigen::VectorXd> qr(q + r * nq, nq), vr(v + r * nv, nv), tr(tau + r * nv, nv);
    pin::aba(m, b->data, ConstRef(qr), ConstRef(vr), ConstRef(tr), pin::Convention::WORLD);
    Eigen::Map<Eigen::VectorXd>(a + r * nv, nv) = b->data.ddq;
  }
}

// g = G(q), the generalized gravity as RNEA(q, 0, 0) (what pin.rneaInParallel computes), for
// `rows` C-ordered rows: q (rows, nq), g (rows, nv).
void pidga_batch_gravity(void* handle, int64_t rows, const double* q, double* g) {
  Batch* b = static_cast<Batch*>(handle);
  const pin::Model& m = b->model;
  const int64_t nq = m.nq, nv = m.nv;
  for (int64_t r = 0; r < rows; ++r) {
    const Eigen::Map<const Eigen::VectorXd> qr(q + r * nq, nq);
    const ConstRef zero(b->zeros);
    pin::rnea(m, b->data, ConstRef(qr), zero, zero);
    Eigen::Map<Eigen::VectorXd>(g + r * nv, nv) = b->data.tau;
  }
}

// Wait up to `seconds` for the counter at `word` to differ from `seen`, spinning (a helper
// thread between two generations stays on its core instead of being put to sleep and woken
// again); 1 when it changed, 0 on time-out. Called through ctypes, without the interpreter's lock.
int64_t pidga_spin_wait(const int64_t* word, int64_t seen, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  for (uint64_t i = 0;; ++i) {
    if (__atomic_load_n(word, __ATOMIC_ACQUIRE) != seen) return 1;
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#else
    std::this_thread::yield();
#endif
    if ((i & 255) == 255 && std::chrono::steady_clock::now() >= end) return 0;
  }
}

}  // extern "C"
