// The one contract every geometric primitive meets: bound -> (cull) -> split or dice. The driver
// never asks what a primitive is. Bounds and grids are in render (camera) space.
// Thread-safety: primitives are immutable once built; split() and dice() may run concurrently.
#pragma once

#include "reyes/attributes.h"
#include "reyes/camera.h"
#include "reyes/grid.h"
#include "reyes/util/bounds.h"

#include <memory>
#include <optional>
#include <vector>

namespace tress {

struct OccluderSet;  // shading/occlusion.h

struct DiceContext {
    const Camera* camera = nullptr;
    int max_grid_size = 256;  ///< Option "limits" "gridsize": micropolygons per grid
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

protected:
    /// Id of the i-th child of a split (i < 4).
    uint64_t child_id(int i) const;

private:
    std::shared_ptr<const Attributes> m_attributes;
    uint64_t m_id;
};

}  // namespace tress
