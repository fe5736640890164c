// The one contract every geometric primitive meets: bound -> (cull) -> split or dice. The driver
// never asks what a primitive is. Bounds and grids are in render (camera) space. A split piece
// may also describe itself by value (PieceRef: which part of its root it is), so the pieces and
// leaves in flight between bands need no heap Primitive each; its root rebuilds it on the
// caller's stack (PieceStorage) when it is bound, split or diced.
// Thread-safety: primitives are immutable once built; split(), dice() and expand() may run
// concurrently.
#pragma once

#include "reyes/attributes.h"
#include "reyes/camera.h"
#include "reyes/grid.h"
#include "reyes/util/bounds.h"

#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <optional>
#include <utility>
#include <vector>

namespace tress {

struct OccluderSet;  // shading/occlusion.h

struct DiceContext {
    const Camera* camera = nullptr;
    int max_grid_size = 256;  ///< Option "limits" "gridsize": micropolygons per grid
};

class Primitive;

/// A split piece held by value: which part of its root primitive it is. Only `root` reads the
/// fields after `id` (their meaning is the root's). The root outlives the piece.
struct PieceRef {
    const Primitive* root = nullptr;  ///< the primitive that rebuilds the piece (expand())
    uint64_t id = 0;                  ///< the piece's stable id
    int32_t index[3] = {0, 0, 0};     ///< root-specific (curves: curve, segment range)
    float t[2] = {0.0f, 1.0f};        ///< root-specific (curves: parameter range of a segment)
    uint8_t kind = 0;                 ///< root-specific
    /// Not the root's: how a PieceHandle holds the piece (compact, borrowed or owned), kept in
    /// the record's padding so that a handle is the 40-byte PieceRef alone.
    uint8_t holder = 0;
};
static_assert(sizeof(PieceRef) == 40);

/// Room on the caller's stack for one piece rebuilt from a PieceRef (or any small primitive).
/// Not copyable; holds at most one primitive at a time and destroys it.
class PieceStorage {
public:
    static constexpr size_t k_bytes = 128;
    PieceStorage() = default;
    PieceStorage(const PieceStorage&) = delete;
    PieceStorage& operator=(const PieceStorage&) = delete;
    ~PieceStorage() { reset(); }

    /// Builds a T in the storage (destroying what was there) and returns it.
    template <typename T, typename... Args>
    T& emplace(Args&&... args) {
        static_assert(sizeof(T) <= k_bytes && alignof(T) <= alignof(std::max_align_t),
                      "piece too large for PieceStorage");
        reset();
        T* p = new (m_bytes) T(std::forward<Args>(args)...);
        m_object = p;
        return *p;
    }
    void reset();

private:
    alignas(std::max_align_t) std::byte m_bytes[k_bytes];
    Primitive* m_object = nullptr;
};

class Primitive {
public:
    explicit Primitive(std::shared_ptr<const Attributes> attributes, uint64_t id = 0)
        : m_attributes(std::move(attributes)), m_id(id) {}
    virtual ~Primitive() = default;

    const Attributes& attributes() const { return *m_attributes; }
    const std::shared_ptr<const Attributes>& shared_attributes() const { return m_attributes; }
    /// Stable id: derived from the primitive's index in the scene and its split path, so it is
    /// the same whatever bucket or thread dices it.
    uint64_t id() const { return m_id; }

    /// Conservative render-space bound, including curve widths.
    virtual Bounds3f bound() const = 0;

    /// Micropolygon counts (nu, nv) for dicing at the attribute's shading rate, or nothing when
    /// the primitive must be split first (too big for one grid, or its size cannot be measured).
    /// Only called for primitives entirely in front of the eye plane.
    virtual std::optional<Vec2i> dice_rate(const DiceContext& ctx) const = 0;

    /// Appends smaller primitives that together cover this one. `ctx` lets a primitive split
    /// along its longest raster direction.
    virtual void split(const DiceContext& ctx, std::vector<std::unique_ptr<Primitive>>& out) const = 0;

    /// Dices into a grid of (rate.x + 1) x (rate.y + 1) vertices.
    virtual void dice(const DiceContext& ctx, Vec2i rate, Grid& grid) const = 0;

    /// Adds this primitive's shadow-casting geometry, in render space, to the occluder set
    /// (implemented in reyes/occluders.cpp). The default adds nothing.
    virtual void add_occluders(OccluderSet& set) const { (void)set; }

    /// True when every child split() makes has a bound() inside this primitive's, up to float
    /// rounding (reyes/split.h piece_cull_raster / piece_cull_depth pad for it), so a bucket may
    /// cull the primitive unsplit wherever it is hidden (curve pieces: their bounds are the boxes
    /// of their Bezier controls, and a child's controls are convex combinations of its parent's).
    /// False (the default) for kinds whose piece bounds may be looser than their parent's.
    virtual bool children_nest() const { return false; }

    /// Describes this piece by value when its root can rebuild it (curve pieces can); false (the
    /// default) when it must stay a Primitive of its own.
    virtual bool compact(PieceRef& ref) const {
        (void)ref;
        return false;
    }

    /// Rebuilds in `storage` a piece that compact() described, this being `ref.root`; the piece
    /// is equal to the one described (bound, rate, split, dice, id). Only called by the root.
    virtual const Primitive& expand(const PieceRef& ref, PieceStorage& storage) const;

protected:
    /// Id of the i-th child of a split (i < 4).
    uint64_t child_id(int i) const;

private:
    std::shared_ptr<const Attributes> m_attributes;
    uint64_t m_id;
};

}  // namespace tress
