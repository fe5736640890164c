// Gauss-Legendre nodes by Newton iteration on the Legendre recurrence, and the sphere rule built on
// them (see sphere_quadrature.h).
#include "support/sphere_quadrature.h"

#include <cmath>
#include <map>
#include <mutex>

namespace tress::test {

namespace {

// P_n(x) and its derivative by the three-term recurrence.
void legendre(int n, double x, double& p, double& dp) {
    double p0 = 1.0, p1 = x;
    for (int k = 2; k <= n; ++k) {
        const double p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
        p0 = p1;
        p1 = p2;
    }
    p = p1;
    dp = n * (x * p1 - p0) / (x * x - 1.0);
}

GaussLegendre compute_gauss_legendre(int n) {
    GaussLegendre gl;
    if (n <= 1) {
        gl.nodes = {0.0};
        gl.weights = {2.0};
        return gl;
    }
    gl.nodes.resize(n);
    gl.weights.resize(n);
    const double pi = 3.14159265358979323846;
    for (int i = 0; i < (n + 1) / 2; ++i) {
        // Tricomi's initial guess for the i-th largest root, then Newton.
        double x = std::cos(pi * (i + 0.75) / (n + 0.5));
        double p = 0.0, dp = 1.0;
        for (int iter = 0; iter < 100; ++iter) {
            legendre(n, x, p, dp);
            const double dx = p / dp;
            x -= dx;
            if (std::abs(dx) < 1e-16) break;
        }
        legendre(n, x, p, dp);
        const double w = 2.0 / ((1.0 - x * x) * dp * dp);
        gl.nodes[i] = -x;
        gl.nodes[n - 1 - i] = x;
        gl.weights[i] = w;
        gl.weights[n - 1 - i] = w;
    }
    return gl;
}

}  // namespace

const GaussLegendre& gauss_legendre(int n) {
    static std::mutex mutex;
    static std::map<int, GaussLegendre> cache;
    const std::lock_guard<std::mutex> lock(mutex);
    auto it = cache.find(n);
    if (it == cache.end()) it = cache.emplace(n, compute_gauss_legendre(n)).first;
    return it->second;  // std::map nodes are stable: safe to use after the lock is released
}

double integrate_gauss(const std::function<double(double)>& f, double a, double b, int n) {
    const GaussLegendre& gl = gauss_legendre(n);
    const double half = 0.5 * (b - a), mid = 0.5 * (a + b);
    double sum = 0.0;
    for (int i = 0; i < n; ++i) sum += gl.weights[i] * f(mid + half * gl.nodes[i]);
    return sum * half;
}

double integrate_sphere(const std::function<double(const Vec3f&)>& f, int n_cos, int n_phi) {
    const GaussLegendre& gl = gauss_legendre(n_cos);
    const double pi = 3.14159265358979323846;
    const double dphi = 2.0 * pi / n_phi;
    double sum = 0.0;
    for (int i = 0; i < n_cos; ++i) {
        const double z = gl.nodes[i];
        const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
        double row = 0.0;
        for (int j = 0; j < n_phi; ++j) {
            const double phi = -pi + (j + 0.5) * dphi;
            const Vec3f w(static_cast<float>(r * std::cos(phi)), static_cast<float>(r * std::sin(phi)),
                          static_cast<float>(z));
            row += f(w);
        }
        sum += gl.weights[i] * row * dphi;
    }
    return sum;
}

}  // namespace tress::test
