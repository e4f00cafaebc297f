// adaptive._native.bench: seconds per call of the compiled kernels, timed in C++ (the
// benchmarks' floors: one ABA, the gravity terms, the inverse dynamics terms). Not used by the toolkit itself.
#include <algorithm>
#include <chrono>
#include <cstdio>

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>

#include "settings.hpp"

namespace nb = nanobind;
using namespace payload_native;

namespace {

// Seconds per call of `call` (which returns a number, so that the loop is kept), over
// `repeats` calls in a tight loop (the benchmarks' floors).
template <typename F>
double seconds_per_call(long repeats, F&& call) {
  double sink = 0.0;
  const auto start = std::chrono::steady_clock::now();
  for (long i = 0; i < repeats; ++i) sink += call();
  const std::chrono::duration<double> took = std::chrono::steady_clock::now() - start;
  if (sink == 12345.6789) std::printf(" ");  // keep the loop
  return took.count() / static_cast<double>(std::max(repeats, 1L));
}

// Seconds per ABA call: the loop's own (`loop`) or Pinocchio's pin::aba.
double aba_seconds(NativeArm& a, const VectorXd& q, const VectorXd& v, const VectorXd& tau,
                   long repeats, bool loop) {
  Dynamics d(a.dynamics);
  VectorXd out(d.nv());
  return seconds_per_call(repeats, [&] {
    if (loop)
      d.aba(q, v, tau, out);
    else
      d.aba_reference(q, v, tau, out);
    return out[0];
  });
}

}  // namespace

void bind_bench(nb::module_ m) {
  m.def(
      "aba_seconds",
      [](NativeArm& a, const VectorXd& q, const VectorXd& v, const VectorXd& tau, long repeats) {
        return aba_seconds(a, q, v, tau, repeats, false);
      },
      "Seconds per call of Pinocchio's ABA (pin::aba) in compiled code (the floor of one "
      "evaluation).");
  m.def(
      "loop_aba_seconds",
      [](NativeArm& a, const VectorXd& q, const VectorXd& v, const VectorXd& tau, long repeats) {
        return aba_seconds(a, q, v, tau, repeats, true);
      },
      "Seconds per call of the loop's own ABA (Pinocchio's passes, the last one for the "
      "accelerations alone).");
  m.def(
      "slotine_li_seconds",
      [](NativeArm& a, const VectorXd& q, const VectorXd& v, const VectorXd& tau, long repeats) {
        Dynamics d(a.dynamics);
        VectorXd kappa(d.nv()), phi(d.nv()), out(d.nv());
        return seconds_per_call(repeats, [&] {
          d.bilinear_terms(q, v, tau, tau, kappa, phi);
          d.aba(q, v, kappa, out);
          return out[0];
        });
      },
      "Seconds per evaluation of Slotine-Li's reference terms and the ABA after them at the "
      "same (q, v), sharing ABA's first pass (the loop's evaluation without the law's "
      "arithmetic).");
  m.def(
      "gravity_seconds",
      [](NativeArm& a, const VectorXd& q, long repeats, bool terms) {
        Dynamics d(a.dynamics);
        VectorXd g0(d.nv()), phi(d.nv());
        return seconds_per_call(repeats, [&] {
          if (terms)
            d.gravity_terms(q, g0, phi);
          else
            d.gravity_with(q, 1.5, g0);
          return g0[0];
        });
      },
      "Seconds per evaluation of the gravity terms (terms=True: G0 and Phi_g, as at each "
      "evaluation along a moving reference; False: G0 + Phi_g m, as at each output sample).");
  m.def(
      "inverse_seconds",
      [](NativeArm& a, const VectorXd& q, const VectorXd& v, const VectorXd& acc, long repeats) {
        Dynamics d(a.dynamics);
        VectorXd kappa(d.nv()), phi(d.nv());
        return seconds_per_call(repeats, [&] {
          d.inverse_terms(q, v, acc, kappa, phi);
          return kappa[0];
        });
      },
      "Seconds per evaluation of the inverse dynamics terms kappa and Phi (the mass) at "
      "(q, v, a): one RNEA and the payload's force (DCAL once per time along the reference).");
  m.def(
      "bilinear_seconds",
      [](NativeArm& a, const VectorXd& q, const VectorXd& v, const VectorXd& acc, long repeats) {
        Dynamics d(a.dynamics);
        VectorXd kappa(d.nv()), phi(d.nv());
        return seconds_per_call(repeats, [&] {
          d.forget();  // each call its own kinematics, as without an ABA after it
          d.bilinear_terms(q, v, acc, acc, kappa, phi);
          return kappa[0];
        });
      },
      "Seconds per evaluation of Slotine-Li's reference terms M a + B(v, w) + g and their "
      "Phi (the mass) in one recursion (once per evaluation).");
}
