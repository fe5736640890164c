// A float image with named channels, the film's output and the input of image writers and
// comparisons. Pixels are interleaved: pixel (x, y) channel c is at ((y * width) + x) * channels + c.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace tress {

struct Image {
    int width = 0, height = 0;
    /// Channel names in order; the beauty is "R", "G", "B", "A", AOVs are "name.R" etc. or "name".
    std::vector<std::string> channels;
    std::vector<float> pixels;
    /// Metadata written into EXR headers (command line, render time, statistics as JSON).
    std::map<std::string, std::string> metadata;

    int channel_count() const { return static_cast<int>(channels.size()); }
    void allocate(int w, int h, std::vector<std::string> names) {
        width = w;
        height = h;
        channels = std::move(names);
        pixels.assign(static_cast<size_t>(w) * h * channels.size(), 0.0f);
    }
    float& at(int x, int y, int c) {
        return pixels[(static_cast<size_t>(y) * width + x) * channels.size() + c];
    }
    float at(int x, int y, int c) const {
        return pixels[(static_cast<size_t>(y) * width + x) * channels.size() + c];
    }
    int find_channel(const std::string& name) const {
        for (size_t i = 0; i < channels.size(); ++i)
            if (channels[i] == name) return static_cast<int>(i);
        return -1;
    }
};

}  // namespace tress
