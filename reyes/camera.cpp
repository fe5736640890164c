#include "reyes/camera.h"

namespace tress {

Camera::Camera(const CameraDesc& d)
    : m_xres(std::max(d.xres, 1)),
      m_yres(std::max(d.yres, 1)),
      m_projection(d.projection),
      m_near(d.near_clip),
      m_far(d.far_clip) {
    if (m_projection == ProjectionKind::perspective)
        m_inv_tan_half_fov = 1.0f / std::tan(radians(std::clamp(d.fov_deg, 1e-3f, 179.9f)) * 0.5f);
    // RISpec: the frame aspect defaults to the image's, and the screen window spans [-1, 1] in
    // the shorter direction.
    const float aspect =
        d.frame_aspect > 0.0f ? d.frame_aspect : m_xres * d.pixel_aspect / static_cast<float>(m_yres);
    m_screen = d.screen_window;
    if (m_screen.empty()) {
        m_screen = aspect >= 1.0f ? Bounds2f({-aspect, -1.0f}, {aspect, 1.0f})
                                  : Bounds2f({-1.0f, -1.0f / aspect}, {1.0f, 1.0f / aspect});
    }
    m_raster_scale = Vec2f(m_xres / (m_screen.max.x - m_screen.min.x),
                           m_yres / (m_screen.max.y - m_screen.min.y));
    // RiCropWindow: pixels whose centres... pbrt and PRMan both take ceil(res * edge).
    auto edge = [](float f, int res) {
        return std::clamp(static_cast<int>(std::ceil(res * std::clamp(f, 0.0f, 1.0f))), 0, res);
    };
    m_crop_x0 = edge(std::min(d.crop[0], d.crop[1]), m_xres);
    m_crop_x1 = edge(std::max(d.crop[0], d.crop[1]), m_xres);
    m_crop_y0 = edge(std::min(d.crop[2], d.crop[3]), m_yres);
    m_crop_y1 = edge(std::max(d.crop[2], d.crop[3]), m_yres);
}

Vec3f Camera::camera_ray_direction(Vec2f raster) const {
    if (m_projection == ProjectionKind::orthographic) return {0.0f, 0.0f, 1.0f};
    const float sx = raster.x / m_raster_scale.x + m_screen.min.x;
    const float sy = m_screen.max.y - raster.y / m_raster_scale.y;
    return glm::normalize(Vec3f(sx / m_inv_tan_half_fov, sy / m_inv_tan_half_fov, 1.0f));
}

Bounds2f Camera::raster_bound(const Bounds3f& b) const {
    Bounds2f r;
    for (int i = 0; i < 8; ++i) {
        const Vec3f c((i & 1) ? b.max.x : b.min.x, (i & 2) ? b.max.y : b.min.y,
                      (i & 4) ? b.max.z : b.min.z);
        r.extend(Vec2f(raster_from_camera(c)));
    }
    return r;
}

}  // namespace tress
