// The bucket hider against a plain stochastic hider written from its definition (Cook et al.
// 1987): every sample of the region tested against both triangles of every micropolygon, in
// grid order, with the hider's own edge-function set-up (so barycentrics round alike), its depth
// rules (nearest opaque hit, fragments behind it dropped, a sample skipped when its opaque hit is
// nearer than the micropolygon's nearest vertex) and its front-to-back compositing. Every fast
// path of reyes/hider.cpp (band and bound rejection, per-row and per-pixel depth early-outs,
// the per-pixel edge test, the stratum window, samples screened several at a time, colours of
// unlit grids taken when hit) must leave every resolved value bit for bit the same, for opaque
// and transparent hair, surface-like grids several micropolygons wide, AOVs, a background and
// strata counts that fill the lanes unevenly (1x1 to 7x2), and grids that store one colour or
// opacity for all their vertices (ShadedGrid::Ci_shared, Oi_shared), which must resolve bit for
// bit as their copies with the value repeated per vertex.
#include "reyes/hider.h"
#include "reyes/util/hash.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <vector>

namespace tress::test {
namespace {

/// Grids nu x nv through [x0, x1) x [y0, y1): ribbons (nu = 2, thin, long) or patches (nu = 5,
/// a few pixels a micropolygon), some transparent, random depths with slopes, some degenerate
/// micropolygons (coincident vertices), with colours and AOVs. With `shared`, every second grid
/// stores one colour for all its vertices, the other ribbons one per row, and every second
/// transparent grid one opacity.
std::vector<std::unique_ptr<ShadedGrid>> grids(int count, uint64_t seed, float x0, float y0,
                                               float x1, float y1, int aov_stride,
                                               bool shared = false) {
    Pcg32 rng(seed);
    std::vector<std::unique_ptr<ShadedGrid>> out;
    for (int n = 0; n < count; ++n) {
        auto g = std::make_unique<ShadedGrid>();
        const bool ribbon = n % 4 != 3;
        g->nu = ribbon ? 2 : 5;
        g->nv = ribbon ? 14 : 6;
        const float angle = 6.2831853f * rng.next_float();
        const Vec2f dir(std::cos(angle), std::sin(angle)), side(-dir.y, dir.x);
        const Vec2f start(x0 + (x1 - x0) * rng.next_float(), y0 + (y1 - y0) * rng.next_float());
        const float z = 2.0f + 3.0f * rng.next_float();
        const float r0 = rng.next_float(), r1 = rng.next_float();
        const float across = ribbon ? 0.2f + 2.0f * r0 : 1.0f + 2.5f * r0;
        const float along = ribbon ? 0.5f + 0.8f * r1 : 1.0f + 2.0f * r1;
        for (int j = 0; j < g->nv; ++j)
            for (int i = 0; i < g->nu; ++i) {
                const float u = float(i) / float(g->nu - 1) - 0.5f;
                Vec2f p = start + dir * (along * float(j) - 0.5f * along * g->nv) +
                          side * (across * u) + 0.3f * Vec2f(rng.next_float(), rng.next_float());
                // A collapsed row now and then: zero-area triangles the hider must skip.
                if (n % 7 == 0 && j == 3) p = start;
                g->raster.push_back(Vec3f(p, z + 0.07f * float(j) - 0.2f * u));
            }
        const size_t nvert = g->raster.size();
        for (size_t v = 0; v < nvert; ++v)
            g->Ci.push_back(Color3f(rng.next_float(), rng.next_float(), rng.next_float()));
        if (n % 3 == 1) {
            g->opaque = false;
            for (size_t v = 0; v < nvert; ++v)
                g->Oi.push_back(v % 5 == 0 ? Color3f(1.0f)
                                           : Color3f(0.2f + 0.7f * rng.next_float()));
        }
        if (shared && n % 2 == 0) {
            g->Ci_shared = g->Ci[nvert / 2];
            g->Ci.clear();
        } else if (shared && g->nu == 2) {
            // A ribbon lit along its centre line: one colour per row.
            for (int j = 0; j < g->nv; ++j) g->Ci[size_t(j)] = g->Ci[size_t(2 * j + 1)];
            g->Ci.resize(size_t(g->nv));
            g->colour_shift = 1;
        }
        if (shared && !g->opaque && n % 4 < 2) {
            g->Oi_shared = Color3f(0.2f + 0.7f * rng.next_float(), 0.5f, 0.3f);
            g->Oi.clear();
        }
        g->aov_stride = aov_stride;
        for (size_t v = 0; v < nvert * size_t(aov_stride); ++v) g->aov.push_back(rng.next_float());
        g->zmin = z;
        compute_band_bounds(*g);
        out.push_back(std::move(g));
    }
    return out;
}

/// A vertex's colour and opacity by the definition of ShadedGrid.
Color3f colour(const ShadedGrid& g, int v) {
    return g.Ci.empty() ? g.Ci_shared : g.Ci[size_t(v) >> g.colour_shift];
}
Color3f opacity(const ShadedGrid& g, int v) { return g.Oi.empty() ? g.Oi_shared : g.Oi[size_t(v)]; }

/// A copy of `g` with its shared colour and opacity repeated per vertex.
std::unique_ptr<ShadedGrid> expanded(const ShadedGrid& g) {
    auto e = std::make_unique<ShadedGrid>(g);
    const int n = g.nu * g.nv;
    e->Ci.clear(), e->Oi.clear();
    for (int v = 0; v < n; ++v) e->Ci.push_back(colour(g, v));
    if (!g.opaque)
        for (int v = 0; v < n; ++v) e->Oi.push_back(opacity(g, v));
    e->colour_shift = 0;
    e->Ci_shared = Color3f(-1.0f), e->Oi_shared = Color3f(-1.0f);  // must not be read
    return e;
}

/// The plain hider: the resolved R G B A + AOV values of every sample of the region, in the
/// BucketHider's sample order (pixel row, column, sample).
class ReferenceHider {
public:
    ReferenceHider(const BucketHider& layout, const HiderSettings& hs)
        : m_hs(hs), m_layout(layout), m_channels(layout.channels()) {
        const int n = (layout.x1() - layout.x0()) * (layout.y1() - layout.y0()) *
                      layout.samples_per_pixel();
        m_z.assign(size_t(n), k_infinity);
        m_hit.resize(size_t(n));
    }

    void sample(const ShadedGrid& g, uint64_t order) {
        const Vec3f* R = g.raster.data();
        for (int j = 0; j + 1 < g.nv; ++j)
            for (int i = 0; i + 1 < g.nu; ++i) {
                const int ia = j * g.nu + i, ib = ia + 1, ic = ia + g.nu + 1, id = ia + g.nu;
                const int verts[2][3] = {{ia, ib, ic}, {ia, ic, id}};
                float xmin = k_infinity, xmax = -k_infinity, ymin = k_infinity, ymax = -k_infinity;
                float zlo = k_infinity;
                for (int v : {ia, ib, ic, id}) {
                    xmin = std::min(xmin, R[v].x), xmax = std::max(xmax, R[v].x);
                    ymin = std::min(ymin, R[v].y), ymax = std::max(ymax, R[v].y);
                    zlo = std::min(zlo, R[v].z);
                }
                if (!std::isfinite(xmin + xmax + ymin + ymax)) continue;
                for (int si = 0; si < int(m_z.size()); ++si) {
                    const Vec2f p = position(si);
                    if (p.x < xmin || p.x > xmax || p.y < ymin || p.y > ymax) continue;
                    if (!(zlo < m_z[size_t(si)])) continue;  // its opaque hit is nearer
                    for (int t = 0; t < 2; ++t) {
                        float l[3];
                        if (!barycentrics(R, verts[t], p, l)) continue;
                        if (l[0] < 0.0f || l[1] < 0.0f || l[2] < 0.0f) continue;
                        if (t == 1 && l[2] == 0.0f) continue;  // edge a-c is the first's
                        write(g, order, si, verts[t], l);
                        break;
                    }
                }
            }
    }

    std::vector<float> resolve() const {
        std::vector<float> value(m_z.size() * size_t(m_channels), 0.0f);
        for (size_t si = 0; si < m_z.size(); ++si) {
            float* dst = &value[si * size_t(m_channels)];
            if (m_z[si] < k_infinity) {
                interpolate(m_hit[si], dst);
                dst[3] = 1.0f;
            } else if (m_hs.background) {
                const Color3f c = m_hs.background(position(int(si)));
                dst[0] = c.x, dst[1] = c.y, dst[2] = c.z;
            }
        }
        std::vector<Fragment> f = m_fragments;
        std::sort(f.begin(), f.end(), [](const Fragment& a, const Fragment& b) {
            if (a.sample != b.sample) return a.sample < b.sample;
            if (a.z != b.z) return a.z < b.z;
            return a.order < b.order;
        });
        std::vector<float> acc(static_cast<size_t>(m_channels)), a(static_cast<size_t>(m_channels));
        for (size_t k = 0; k < f.size();) {
            const int si = f[k].sample;
            std::fill(acc.begin(), acc.end(), 0.0f);
            Color3f T(1.0f);
            bool any = false;
            for (; k < f.size() && f[k].sample == si; ++k) {
                if (!(f[k].z < m_z[size_t(si)])) continue;
                any = true;
                interpolate(f[k].hit, a.data());
                const Color3f w = T * f[k].Oi;
                acc[0] += w.x * a[0], acc[1] += w.y * a[1], acc[2] += w.z * a[2];
                const float wa = (w.x + w.y + w.z) / 3.0f;
                for (int c = 4; c < m_channels; ++c) acc[size_t(c)] += wa * a[size_t(c)];
                T *= Color3f(1.0f) - f[k].Oi;
            }
            if (!any) continue;
            float* dst = &value[size_t(si) * size_t(m_channels)];
            const float ta = (T.x + T.y + T.z) / 3.0f;
            dst[0] = acc[0] + T.x * dst[0];
            dst[1] = acc[1] + T.y * dst[1];
            dst[2] = acc[2] + T.z * dst[2];
            dst[3] = 1.0f - ta * (1.0f - dst[3]);
            for (int c = 4; c < m_channels; ++c) dst[c] = acc[size_t(c)] + ta * dst[c];
        }
        return value;
    }

private:
    struct Hit {
        const ShadedGrid* grid = nullptr;
        int v[3] = {0, 0, 0};
        float l[3] = {0.0f, 0.0f, 0.0f};
    };
    struct Fragment {
        int sample;
        float z;
        uint64_t order;
        Hit hit;
        Color3f Oi;
    };

    Vec2f position(int si) const {
        const int spp = m_layout.samples_per_pixel(), w = m_layout.x1() - m_layout.x0();
        const int pixel = si / spp;
        return m_layout.sample_position(m_layout.x0() + pixel % w, m_layout.y0() + pixel / w,
                                        si % spp);
    }
    // The hider's set-up of barycentric k: the edge function of the opposite edge over the area.
    static bool barycentrics(const Vec3f* R, const int v[3], Vec2f p, float l[3]) {
        const Vec2f q[3] = {Vec2f(R[v[0]]), Vec2f(R[v[1]]), Vec2f(R[v[2]])};
        const float area =
            (q[1].x - q[0].x) * (q[2].y - q[0].y) - (q[1].y - q[0].y) * (q[2].x - q[0].x);
        if (!(area != 0.0f && std::isfinite(area))) return false;
        const float inv = 1.0f / area;
        for (int k = 0; k < 3; ++k) {
            const Vec2f& e0 = q[(k + 1) % 3];
            const Vec2f& e1 = q[(k + 2) % 3];
            const float A = -(e1.y - e0.y) * inv, B = (e1.x - e0.x) * inv;
            const float C = ((e1.y - e0.y) * e0.x - (e1.x - e0.x) * e0.y) * inv;
            l[k] = A * p.x + B * p.y + C;
        }
        return true;
    }
    void write(const ShadedGrid& g, uint64_t order, int si, const int v[3], const float l[3]) {
        const float z = l[0] * g.raster[v[0]].z + l[1] * g.raster[v[1]].z + l[2] * g.raster[v[2]].z;
        if (!(z >= m_hs.near_clip && z <= m_hs.far_clip) || z >= m_z[size_t(si)]) return;
        const Color3f Oi =
            g.opaque ? Color3f(1.0f)
                     : l[0] * opacity(g, v[0]) + l[1] * opacity(g, v[1]) + l[2] * opacity(g, v[2]);
        const Hit hit{&g, {v[0], v[1], v[2]}, {l[0], l[1], l[2]}};
        if (g.opaque || (Oi.x >= 1.0f && Oi.y >= 1.0f && Oi.z >= 1.0f)) {
            m_z[size_t(si)] = z;
            m_hit[size_t(si)] = hit;
        } else {
            m_fragments.push_back({si, z, order, hit, Oi});
        }
    }
    // Ci into dst[0..2], the AOVs into dst[4..]; dst[3] is left alone.
    void interpolate(const Hit& h, float* dst) const {
        const ShadedGrid& g = *h.grid;
        const Color3f Ci = h.l[0] * colour(g, h.v[0]) + h.l[1] * colour(g, h.v[1]) +
                           h.l[2] * colour(g, h.v[2]);
        dst[0] = Ci.x, dst[1] = Ci.y, dst[2] = Ci.z;
        const int gs = g.aov_stride;
        for (int k = 0; k < gs; ++k)
            dst[4 + k] = h.l[0] * g.aov[size_t(h.v[0]) * gs + k] +
                         h.l[1] * g.aov[size_t(h.v[1]) * gs + k] +
                         h.l[2] * g.aov[size_t(h.v[2]) * gs + k];
    }

    HiderSettings m_hs;
    const BucketHider& m_layout;
    int m_channels;
    std::vector<float> m_z;
    std::vector<Hit> m_hit;
    std::vector<Fragment> m_fragments;
};

struct Case {
    int sx, sy, count, aovs;
    bool background;
    bool shared = false;
};

TEST(HiderReference, EveryResolvedSampleEqualsThePlainHiderBitForBit) {
    // The last two with shared colours and opacities and colours per row.
    const Case cases[] = {{4, 4, 150, 0, false},      {4, 4, 100, 0, true},  {1, 1, 120, 2, false},
                          {3, 2, 200, 0, true},       {5, 3, 150, 3, false}, {7, 2, 150, 0, false},
                          {2, 5, 250, 1, true},       {4, 4, 150, 0, false, true},
                          {3, 2, 200, 2, true, true}};
    int round = 0;
    for (const Case& c : cases) {
        ++round;
        HiderSettings hs;
        hs.samples_x = c.sx, hs.samples_y = c.sy;
        hs.seed = 100 + uint64_t(round);
        hs.aov_floats = c.aovs;
        hs.near_clip = 2.2f;  // some fragments and hits fall in front of the near plane
        hs.far_clip = 7.0f;
        if (c.background)
            hs.background = [](Vec2f r) { return Color3f(0.01f * r.x, 0.02f * r.y, 0.5f); };
        const int x0 = 30, y0 = 50, x1 = 48, y1 = 68;
        // A hider reused from another bucket, so stale samples would show.
        BucketHider h(hs, 0, 0, 18, 18);
        {
            const auto warm = grids(60, 7, 0, 0, 18, 18, c.aovs);
            uint64_t order = 0;
            for (const auto& g : warm) h.sample(*g, order++);
            h.resolve();
        }
        h.reset(x0, y0, x1, y1);
        const auto gs = grids(c.count, 1000 + uint64_t(round), x0 - 3.0f, y0 - 3.0f, x1 + 3.0f,
                              y1 + 3.0f, c.aovs, c.shared);
        ReferenceHider ref(h, hs);
        // Nearest first, as the bucket loop hands them, so the depth early-outs fire.
        std::vector<size_t> order(gs.size());
        for (size_t k = 0; k < order.size(); ++k) order[k] = k;
        std::sort(order.begin(), order.end(),
                  [&](size_t a, size_t b) { return gs[a]->zmin < gs[b]->zmin; });
        for (size_t k : order) {
            h.sample(*gs[k], k);
            ref.sample(*gs[k], k);
        }
        h.resolve();
        const std::vector<float> want = ref.resolve();
        const int spp = h.samples_per_pixel(), ch = h.channels();
        int hit = 0, empty = 0, blended = 0;
        for (int py = y0; py < y1; ++py)
            for (int px = x0; px < x1; ++px)
                for (int s = 0; s < spp; ++s) {
                    const size_t si = size_t(((py - y0) * (x1 - x0) + (px - x0)) * spp + s);
                    const float* got = h.sample_value(px, py, s);
                    const float* exp = &want[si * size_t(ch)];
                    ASSERT_EQ(std::memcmp(got, exp, sizeof(float) * size_t(ch)), 0)
                        << "case " << round << " pixel " << px << "," << py << " sample " << s
                        << ": " << got[0] << " " << got[3] << " vs " << exp[0] << " " << exp[3];
                    (exp[3] == 1.0f ? hit : exp[3] == 0.0f ? empty : blended) += 1;
                }
        // Opaque, empty and composited samples all occur, or part of the hider went untested.
        EXPECT_GT(hit, 0) << round;
        EXPECT_GT(empty, 0) << round;
        EXPECT_GT(blended, 0) << round;
    }
}

TEST(HiderReference, SharedColoursResolveAsTheirPerVertexCopies) {
    // The hider reads a shared colour (or a row's) with the same sum of products as per-vertex
    // colours (w0 c + w1 c + w2 c, which need not round to c): the same values bit for bit.
    HiderSettings hs;
    hs.samples_x = hs.samples_y = 4;
    hs.seed = 5;
    hs.aov_floats = 1;
    const int x0 = 10, y0 = 20, x1 = 30, y1 = 36;
    const auto shared = grids(200, 77, x0 - 3.0f, y0 - 3.0f, x1 + 3.0f, y1 + 3.0f, 1, true);
    int stored_once = 0, per_row = 0;
    std::vector<std::unique_ptr<ShadedGrid>> copies;
    for (const auto& g : shared) {
        stored_once += g->Ci.empty() + g->Oi.empty() * !g->opaque;
        per_row += g->colour_shift;
        copies.push_back(expanded(*g));
    }
    ASSERT_GT(stored_once, 100);
    ASSERT_GE(per_row, 40);
    BucketHider a(hs, x0, y0, x1, y1), b(hs, x0, y0, x1, y1);
    for (size_t k = 0; k < shared.size(); ++k) {
        a.sample(*shared[k], k);
        b.sample(*copies[k], k);
    }
    a.resolve();
    b.resolve();
    int blended = 0;
    for (int py = y0; py < y1; ++py)
        for (int px = x0; px < x1; ++px)
            for (int s = 0; s < a.samples_per_pixel(); ++s) {
                ASSERT_EQ(std::memcmp(a.sample_value(px, py, s), b.sample_value(px, py, s),
                                      sizeof(float) * size_t(a.channels())),
                          0)
                    << px << "," << py << " sample " << s;
                const float alpha = a.sample_value(px, py, s)[3];
                blended += alpha > 0.0f && alpha < 1.0f;
            }
    EXPECT_GT(blended, 0);
}

}  // namespace
}  // namespace tress::test
