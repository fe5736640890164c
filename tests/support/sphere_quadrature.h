// Deterministic quadrature over the unit sphere for tests: Gauss-Legendre nodes on any interval,
// and the integral of f(w) dw over the sphere as Gauss-Legendre in cos(theta) = w.z times the
// uniform (periodic trapezoid) rule in phi = atan2(w.y, w.x). Smooth integrands converge
// spectrally; narrow lobes need a finer grid or an adaptive rule in the test itself.
#pragma once

#include "reyes/util/math.h"

#include <functional>
#include <vector>

namespace tress::test {

/// Nodes and weights of the n-point Gauss-Legendre rule on [-1, 1] (Newton on P_n; cached).
struct GaussLegendre {
    std::vector<double> nodes, weights;
};
const GaussLegendre& gauss_legendre(int n);

/// Integral of f over [a, b] with the n-point Gauss-Legendre rule.
double integrate_gauss(const std::function<double(double)>& f, double a, double b, int n);

/// Deterministic integral over the unit sphere of f(w) dw (Gauss-Legendre in cos theta x uniform in
/// phi, with the given resolution). For narrow lobes use your own adaptive variant in your tests.
double integrate_sphere(const std::function<double(const Vec3f&)>& f, int n_cos = 256,
                        int n_phi = 512);

}  // namespace tress::test
