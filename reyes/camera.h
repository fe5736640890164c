// The RenderMan camera: Format, FrameAspectRatio, ScreenWindow, CropWindow, Projection and
// Clipping, and the maps between camera space (left-handed, eye at the origin, +z forward),
// screen space and raster space (pixels, y down). Immutable after construction; thread-safe.
#pragma once

#include "reyes/util/bounds.h"
#include "reyes/util/math.h"

namespace tress {

enum class ProjectionKind { perspective, orthographic };

struct CameraDesc {
    int xres = 640, yres = 480;
    float pixel_aspect = 1.0f;
    float frame_aspect = -1.0f;           ///< < 0: derived from the format
    Bounds2f screen_window;               ///< empty: derived from the frame aspect
    float crop[4] = {0.0f, 1.0f, 0.0f, 1.0f};  ///< xmin xmax ymin ymax, in [0,1]
    ProjectionKind projection = ProjectionKind::orthographic;
    float fov_deg = 90.0f;
    float near_clip = 1e-10f, far_clip = 1e30f;
};

class Camera {
public:
    explicit Camera(const CameraDesc& desc);

    int xres() const { return m_xres; }
    int yres() const { return m_yres; }
    ProjectionKind projection() const { return m_projection; }
    float near_clip() const { return m_near; }
    float far_clip() const { return m_far; }

    /// First and one-past-last pixel of the crop window, in x and y.
    int crop_x0() const { return m_crop_x0; }
    int crop_x1() const { return m_crop_x1; }
    int crop_y0() const { return m_crop_y0; }
    int crop_y1() const { return m_crop_y1; }

    /// Raster position (pixels, y down) and camera depth of a camera-space point with z > 0
    /// (any z for orthographic).
    Vec3f raster_from_camera(const Vec3f& p) const {
        float sx = p.x, sy = p.y;
        if (m_projection == ProjectionKind::perspective) {
            sx *= m_inv_tan_half_fov / p.z;
            sy *= m_inv_tan_half_fov / p.z;
        }
        return {(sx - m_screen.min.x) * m_raster_scale.x, (m_screen.max.y - sy) * m_raster_scale.y,
                p.z};
    }

    /// The unit direction from the eye through a raster position (perspective), or +z.
    Vec3f camera_ray_direction(Vec2f raster) const;

    /// Unit vector from a camera-space point towards the viewer.
    Vec3f view_vector(const Vec3f& p) const {
        return m_projection == ProjectionKind::perspective ? -glm::normalize(p)
                                                           : Vec3f(0.0f, 0.0f, -1.0f);
    }

    /// Raster-space bound of a camera-space box that lies entirely in front of the eye plane.
    Bounds2f raster_bound(const Bounds3f& b) const;

private:
    int m_xres, m_yres;
    ProjectionKind m_projection;
    float m_inv_tan_half_fov = 1.0f;
    float m_near, m_far;
    Bounds2f m_screen;
    Vec2f m_raster_scale;
    int m_crop_x0, m_crop_x1, m_crop_y0, m_crop_y1;
};

}  // namespace tress
