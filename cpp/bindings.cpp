// The Python module adaptive._native (adaptive/native.py is its Python side): the arm's
// compiled twin, the settings of a run as classes filled by name, one closed-loop run, and
// two kernels of the verdict (frame positions, the first limit violation). The timers are
// the submodule `bench` (bench.cpp).
#include <optional>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/map.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include "integrators.hpp"
#include "laws.hpp"
#include "loop.hpp"
#include "settings.hpp"

#ifndef PAYLOAD_NATIVE_INTERFACE
#error "PAYLOAD_NATIVE_INTERFACE: CMakeLists.txt reads it from adaptive/native.py"
#endif

namespace nb = nanobind;
using namespace payload_native;

void bind_bench(nb::module_ m);  // bench.cpp

namespace {

NativeArm* make_arm(const std::vector<int>& parents, const std::vector<std::string>& types,
                    const RowMatrix& axes, const RowMatrix& placements,
                    const RowMatrix& inertias, const VectorXd& armature,
                    const Eigen::Vector3d& gravity, int payload_joint, const VectorXd& unit,
                    const MatrixXd& mass_map, const MatrixXd& moments_map,
                    const VectorXd& params) {
  const std::size_t nj = parents.size();
  if (types.size() != nj || static_cast<std::size_t>(axes.rows()) != nj ||
      static_cast<std::size_t>(placements.rows()) != nj ||
      static_cast<std::size_t>(inertias.rows()) != nj || axes.cols() != 3 ||
      placements.cols() != 12 || inertias.cols() != 13)
    throw std::invalid_argument(
        "one row per joint: axes (3), placements (rotation 9, translation 3), inertias "
        "(mass, lever 3, inertia 9)");
  if (unit.size() != 13) throw std::invalid_argument("unit payload: mass, lever 3, inertia 9");
  JointSpec one;
  one.mass = unit[0];
  one.lever = unit.segment(1, 3);
  for (int r = 0; r < 3; ++r)
    for (int col = 0; col < 3; ++col) one.inertia(r, col) = unit[4 + 3 * r + col];
  std::vector<JointSpec> joints(nj);
  for (std::size_t i = 0; i < nj; ++i) {
    JointSpec& j = joints[i];
    j.parent = parents[i];
    j.type = types[i];
    j.axis = axes.row(i).transpose();
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 3; ++col) {
        j.rotation(r, col) = placements(i, 3 * r + col);
        j.inertia(r, col) = inertias(i, 4 + 3 * r + col);
      }
    j.translation = placements.row(i).segment(9, 3).transpose();
    j.mass = inertias(i, 0);
    j.lever = inertias.row(i).segment(1, 3).transpose();
  }
  const long np = 10 * static_cast<long>(nj);
  if (mass_map.rows() != np || mass_map.cols() != 1 || moments_map.rows() != np ||
      moments_map.cols() != 4 || params.size() != np)
    throw std::invalid_argument("the gravity maps must have 10 rows per joint");
  return new NativeArm{Dynamics(joints, armature, gravity, payload_joint, one), mass_map,
                       moments_map, params};
}

// One run of the loop of the law L (the rest of simulate, once the law is known).
template <class L>
nb::tuple run_loop(NativeArm& arm, const VectorXd& payload_inertia, const LawSettings& law,
                   const ReferenceSettings& reference, const MotorSettings& motor,
                   const IntegratorSettings& integrator, const SamplingSettings& sampling,
                   const VectorXd& x0, double t_end, double dt) {
  const int n = arm.dynamics.nv();
  const int nz = static_cast<int>(x0.size()) - 2 * n;
  if (nz < 0 || !L::fits(law, n, nz, static_cast<long>(arm.params.size())))
    throw std::invalid_argument("state, gains and law do not fit the arm");
  Loop<L> loop(arm, n, nz);
  {
    Eigen::Matrix3d I;
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 3; ++col) I(r, col) = payload_inertia[4 + 3 * r + col];
    loop.plant.set_payload_inertia(payload_inertia[0], payload_inertia.segment(1, 3), I);
  }
  loop.configure_sampling(sampling);
  loop.configure(law, reference, motor);
  Run run;
  RowMatrix x, demand;
  {
    nb::gil_scoped_release release;
    std::vector<double> stops;  // a sampled reference's inner samples, within the run
    const double t_last = std::nearbyint(t_end / dt) * dt;
    const VectorXd& ts = reference.ts;
    VectorXd start = x0;
    long every = 0;
    if (loop.sampled) {  // the controller's samples (adaptive/sampling.py: samples)
      const long count = static_cast<long>(std::ceil(t_end / sampling.period - 1e-9));
      for (long i = 1; i < count; ++i) {
        const double ti = static_cast<double>(i) * sampling.period;
        if (ti < t_end * (1.0 - 1e-12) && ti > 0.0 && ti < t_last) stops.push_back(ti);
      }
      loop.sample(0.0, start);
      every = std::lround(sampling.period / (dt / static_cast<double>(integrator.substeps)));
    } else if (reference.kind == ReferenceKind::samples) {
      for (long i = 1; i + 1 < ts.size(); ++i)
        if (ts[i] > 0.0 && ts[i] < t_last) stops.push_back(ts[i]);
    }
    run = integrator.method == Method::dopri5
              ? dopri5(loop, start, t_end, dt, integrator, loop.uses_switch(), stops)
              : rk4(loop, start, t_end, dt, integrator, every);
    // the demand on the output grid, from the form that was integrated
    if (run.status == RunStatus::interrupted) run.rows = 0;
    x = run.x.topRows(run.rows);
    demand.resize(run.rows, n);
    VectorXd xi(x.cols()), ui(n);
    for (long i = 0; i < run.rows; ++i) {
      xi = x.row(i).transpose();
      if (loop.sampled)
        loop.held_at(static_cast<double>(i) * dt, ui);
      else
        loop.grid_demand(static_cast<double>(i) * dt, xi, ui);
      demand.row(i) = ui.transpose();
    }
  }
  if (run.status == RunStatus::interrupted) throw nb::python_error();  // the KeyboardInterrupt
  return nb::make_tuple(x, demand, run.status, run.message, loop.nfev, run.nsteps, run.nrej);
}

nb::tuple simulate(NativeArm& arm, const VectorXd& payload_inertia, const LawSettings& law,
                   const ReferenceSettings& reference, const MotorSettings& motor,
                   const IntegratorSettings& integrator, const SamplingSettings& sampling,
                   const VectorXd& x0, double t_end, double dt) {
  if (payload_inertia.size() != 13)
    throw std::invalid_argument("payload inertia: mass, lever 3, inertia 9");
  nb::object out;
  const bool known = Laws::visit(law.kind, [&](auto* tag) {
    using L = std::remove_pointer_t<decltype(tag)>;
    out = run_loop<L>(arm, payload_inertia, law, reference, motor, integrator, sampling, x0,
                      t_end, dt);
  });
  if (!known) throw std::invalid_argument("no compiled law '" + law.kind + "'");
  return nb::borrow<nb::tuple>(out);
}

// The law's demand at each (ts[i], xs.row(i)) along the reference (no motor, no payload):
// its terms from the table or the direct pass as the law's `tabulate` number says, and the
// direct passes its tables took (tests/test_terms_table.py).
nb::tuple demands(NativeArm& arm, const LawSettings& law, const ReferenceSettings& reference,
                  const VectorXd& ts, const RowMatrix& xs) {
  const int n = arm.dynamics.nv();
  const int nz = static_cast<int>(xs.cols()) - 2 * n;
  if (xs.rows() != ts.size()) throw std::invalid_argument("ts and xs: one state per time");
  RowMatrix out(xs.rows(), n);
  long passes = 0;
  const bool known = Laws::visit(law.kind, [&](auto* tag) {
    using L = std::remove_pointer_t<decltype(tag)>;
    if (nz < 0 || !L::fits(law, n, nz, static_cast<long>(arm.params.size())))
      throw std::invalid_argument("state, gains and law do not fit the arm");
    Loop<L> loop(arm, n, nz);
    loop.configure(law, reference, MotorSettings{});
    VectorXd x(xs.cols()), u(n);
    for (long i = 0; i < ts.size(); ++i) {
      x = xs.row(i).transpose();
      loop.demand(ts[i], x, u);
      out.row(i) = u.transpose();
    }
    passes = loop.law.table.passes;
  });
  if (!known) throw std::invalid_argument("no compiled law '" + law.kind + "'");
  return nb::make_tuple(out, passes);
}

// The settings as classes whose fields Python sets by name, the enums by their names.
void bind_settings(nb::module_& m) {
  nb::enum_<RunStatus>(m, "RunStatus")
      .value("completed", RunStatus::completed)
      .value("diverged", RunStatus::diverged)
      .value("step_underflow", RunStatus::step_underflow)
      .value("out_of_budget", RunStatus::out_of_budget)
      .value("interrupted", RunStatus::interrupted);
  nb::enum_<ReferenceKind>(m, "ReferenceKind")
      .value("set_point", ReferenceKind::set_point)
      .value("quintic", ReferenceKind::quintic)
      .value("set_points", ReferenceKind::set_points)
      .value("samples", ReferenceKind::samples);
  nb::enum_<MotorKind>(m, "MotorKind")
      .value("none", MotorKind::none)
      .value("constant", MotorKind::constant)
      .value("line", MotorKind::line)
      .value("current_limited", MotorKind::current_limited);
  nb::enum_<Method>(m, "Method").value("dopri5", Method::dopri5).value("rk4", Method::rk4);
  nb::class_<LawSettings>(m, "Law")
      .def(nb::init<>())
      .def_rw("kind", &LawSettings::kind)
      .def_rw("numbers", &LawSettings::numbers)
      .def_rw("matrices", &LawSettings::matrices)
      .def_rw("friction", &LawSettings::friction);
  nb::class_<ReferenceSettings>(m, "Reference")
      .def(nb::init<>())
      .def_rw("kind", &ReferenceSettings::kind)
      .def_rw("q0", &ReferenceSettings::q0)
      .def_rw("qf", &ReferenceSettings::qf)
      .def_rw("duration", &ReferenceSettings::duration)
      .def_rw("points", &ReferenceSettings::points)
      .def_rw("dwell", &ReferenceSettings::dwell)
      .def_rw("move", &ReferenceSettings::move)
      .def_rw("ts", &ReferenceSettings::ts)
      .def_rw("qs", &ReferenceSettings::qs)
      .def_rw("vs", &ReferenceSettings::vs)
      .def_rw("accs", &ReferenceSettings::accs);
  nb::class_<MotorSettings>(m, "Motor")
      .def(nb::init<>())
      .def_rw("kind", &MotorSettings::kind)
      .def_rw("stall", &MotorSettings::stall)
      .def_rw("slope", &MotorSettings::slope);
  nb::class_<SamplingSettings>(m, "Sampling")
      .def(nb::init<>())
      .def_rw("on", &SamplingSettings::on)
      .def_rw("period", &SamplingSettings::period)
      .def_rw("delay", &SamplingSettings::delay)
      .def_rw("resolution", &SamplingSettings::resolution);
  nb::class_<IntegratorSettings>(m, "Integrator")
      .def(nb::init<>())
      .def_rw("method", &IntegratorSettings::method)
      .def_rw("rtol", &IntegratorSettings::rtol)
      .def_rw("atol", &IntegratorSettings::atol)
      .def_rw("max_step", &IntegratorSettings::max_step)
      .def_rw("max_steps", &IntegratorSettings::max_steps)
      .def_rw("substeps", &IntegratorSettings::substeps)
      .def_rw("bound", &IntegratorSettings::bound);
}

// Slotine-Li's terms' arguments: q, v, w and a of nv values each (`name` says whose).
void check_terms(const char* name, int n, const VectorXd& q, const VectorXd& v,
                 const VectorXd& w, const VectorXd& acc) {
  if (q.size() != n || v.size() != n || w.size() != n || acc.size() != n)
    throw std::invalid_argument(std::string(name) + ": q, v, w and a of nv values each");
}

}  // namespace

NB_MODULE(_native, m) {
  m.doc() = "The saturated closed loop, compiled (adaptive.native is its Python side).";
  // adaptive/native.py's INTERFACE, read from that file by CMakeLists.txt (one number)
  m.attr("INTERFACE") = PAYLOAD_NATIVE_INTERFACE;
  m.attr("LAWS") = Laws::names();  // the kinds of law the loop runs (laws.hpp)
  bind_settings(m);
  nb::class_<NativeArm>(m, "NativeArm")
      .def_prop_ro("nv", [](const NativeArm& a) { return a.dynamics.nv(); })
      .def(
          "set_friction",
          [](NativeArm& a, const VectorXd& viscous, const VectorXd& coulomb,
             const VectorXd& width) {
            const int n = a.dynamics.nv();
            if (viscous.size() != n || coulomb.size() != n || width.size() != n ||
                !(width.array() > 0.0).all())
              throw std::invalid_argument("friction: nv viscous, Coulomb and width > 0 values");
            a.viscous = viscous;
            a.coulomb = coulomb;
            a.width = width;
            a.friction = viscous.any() || coulomb.any();
          },
          "The joints' friction b v + f_c tanh(v / width), N m (robot.Drives).")
      .def(
          "aba",
          [](NativeArm& a, const VectorXd& q, const VectorXd& v, const VectorXd& tau) {
            VectorXd out(a.dynamics.nv());
            a.dynamics.aba(q, v, tau, out);
            return out;
          },
          "Accelerations of the arm as built (its own model, without a payload); not "
          "thread-safe (one Data per arm): the loop itself uses its own copy.")
      .def(
          "slotine_li_terms",
          [](NativeArm& a, const VectorXd& q, const VectorXd& v, const VectorXd& w,
             const VectorXd& acc) {
            const int n = a.dynamics.nv();
            check_terms("slotine_li_terms", n, q, v, w, acc);
            VectorXd kappa(n), phi(n);
            a.dynamics.bilinear_terms(q, v, w, acc, kappa, phi);
            return nb::make_tuple(kappa, phi);
          },
          "(kappa, Phi): M(q) a + C(q, v) w + g(q) of the arm's own model and of the 1 kg "
          "payload alone (C by the Christoffel symbols), in one recursion on the first pass of "
          "ABA at (q, v), which an `aba` at the same (q, v) then shares (Slotine-Li's terms at "
          "each evaluation); not thread-safe.")
      .def(
          "slotine_li_parameter_terms",
          [](NativeArm& a, const VectorXd& q, const VectorXd& v, const VectorXd& w,
             const VectorXd& acc) {
            const int n = a.dynamics.nv();
            check_terms("slotine_li_parameter_terms", n, q, v, w, acc);
            VectorXd kappa(n);
            Eigen::MatrixXd y;
            a.dynamics.bilinear_parameter_terms(q, v, w, acc, kappa, y);
            return nb::make_tuple(kappa, y);
          },
          "(kappa, Y): as slotine_li_terms, with Y (nv x 10) the joint torque regressor's "
          "columns of the payload joint's body at the same shared velocity products (Slotine-Li "
          "estimating the payload's moments or its rigid body); not thread-safe.")
      .def(
          "gravity_terms",
          [](NativeArm& a, const VectorXd& q) {
            VectorXd g0(a.dynamics.nv()), phi(a.dynamics.nv());
            a.dynamics.gravity_terms(q, g0, phi);
            return nb::make_tuple(phi, g0);
          },
          "(Phi_g(q), G0(q)) as the loop computes them along a moving reference (one gravity "
          "pass and the payload's backward pass); not thread-safe.")
      .def(
          "gravity",
          [](NativeArm& a, const VectorXd& q, double mass) {
            VectorXd out(a.dynamics.nv());
            a.dynamics.gravity_with(q, mass, out);
            return out;
          },
          "G0(q) + Phi_g(q) m in one gravity pass, as the loop computes the demand on its "
          "output grid; not thread-safe.")
      .def(
          "torque_parts",
          [](NativeArm& a, const RowMatrix& qs, const RowMatrix& vs, const RowMatrix& as) {
            const int n = a.dynamics.nv();
            if (qs.cols() != n || vs.cols() != n || as.cols() != n || vs.rows() != qs.rows() ||
                as.rows() != qs.rows())
              throw std::invalid_argument("q, v, a: N x nv samples each");
            RowMatrix tau0(qs.rows(), n), phi(qs.rows(), n);
            {
              nb::gil_scoped_release release;
              const std::lock_guard<std::mutex> guard(a.busy);  // the arm's own Data
              VectorXd k(n), p(n);
              for (Eigen::Index i = 0; i < qs.rows(); ++i) {
                a.dynamics.inverse_terms(qs.row(i).transpose(), vs.row(i).transpose(),
                                         as.row(i).transpose(), k, p);
                tau0.row(i) = k.transpose();
                phi.row(i) = p.transpose();
              }
            }
            return nb::make_tuple(tau0, phi);
          },
          "(tau0, Phi) at N samples (robot.Arm.torque_parts): RNEA of the arm's own model "
          "(the rotor inertia included) and the 1 kg payload's share; thread-safe.")
      .def(
          "ik_attempt",
          [](const NativeArm& a, const VectorXd& seed, const Eigen::Vector3d& target,
             std::optional<Eigen::Matrix3d> rotation, int joint, const Eigen::Matrix3d& R,
             const Eigen::Vector3d& p, double tolerance, int max_iterations, double damping,
             int stall, double max_step) {
            const IKSettings s{tolerance, max_iterations, damping, stall, max_step};
            IKAttempt out;
            {
              nb::gil_scoped_release release;
              out = a.dynamics.ik_attempt(seed, target, rotation ? &*rotation : nullptr, joint,
                                          R, p, s);
            }
            return nb::make_tuple(out.q, out.error, out.iterations);
          },
          "(q, error, iterations): one attempt of robot/ik.py's inverse kinematics from seed "
          "for the frame on `joint` at (R, p) (rotation None: the position only); "
          "thread-safe.")
      .def(
          "frame_positions",
          [](const NativeArm& a, const RowMatrix& qs, int joint, const Eigen::Matrix3d& R,
             const Eigen::Vector3d& p) {
            RowMatrix out;
            {
              nb::gil_scoped_release release;
              out = a.dynamics.frame_positions(qs, joint, R, p);
            }
            return out;
          },
          "Positions (N, 3) in the world frame of the frame on `joint` at (R, p), at the "
          "configurations qs (N, nq): forward kinematics in compiled code; thread-safe.");
  m.def(
      "first_limit_violation",
      [](const RowMatrix& q, const RowMatrix& v, const VectorXd& lower, const VectorXd& upper,
         const VectorXd& vmax, double tol) {
        // payload/limits.py: the first sample with a joint out of its range or over its speed
        // (a position before a speed in that sample, the first joint of each), or row -1
        const long n = q.cols();
        if (v.rows() != q.rows() || v.cols() != n || lower.size() != n || upper.size() != n ||
            vmax.size() != n)
          throw std::invalid_argument("q, v (N x n) and the limits (n) do not fit");
        for (long k = 0; k < q.rows(); ++k) {
          long speed = -1;
          for (long i = 0; i < n; ++i) {
            const double x = q(k, i);
            if (x < lower[i] - tol || x > upper[i] + tol) return nb::make_tuple(k, i, false);
            if (speed < 0 && std::abs(v(k, i)) > vmax[i] + tol) speed = i;
          }
          if (speed >= 0) return nb::make_tuple(k, speed, true);
        }
        return nb::make_tuple(-1L, -1L, false);
      },
      "(row, joint, is_speed) of the first sample out of the limits, row -1 if none.");
  m.def("make_arm", &make_arm, nb::rv_policy::take_ownership);
  m.def("demands", &demands,
        "The law's demand at each (t, x) along the reference, and its tables' direct passes.");
  m.def("simulate", &simulate,
        "One closed-loop run: (x, demand, status, message, nfev, nsteps, nrejected).");
  bind_bench(m.def_submodule("bench", "Timers of the compiled kernels (benchmarks/)."));
}
