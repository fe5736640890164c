// Tests of image output and input (reyes/output.*): EXR round trips keep channels, values and
// metadata; display formats follow the OCIO view of the shipped config; config selection ($OCIO,
// option) and every failure path give messages naming the file or config.
#include "reyes/output.h"

#include <OpenImageIO/imageio.h>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace tress {
namespace {

namespace fs = std::filesystem;

/// A fresh directory per test, removed afterwards.
class OutputTest : public ::testing::Test {
  protected:
    void SetUp() override {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        m_dir = fs::temp_directory_path() /
                fmt::format("tress_output_test_{}_{}", getpid(), info->name());
        fs::create_directories(m_dir);
        if (const char* env = std::getenv("OCIO")) m_saved_ocio = env;
        unsetenv("OCIO");
    }
    void TearDown() override {
        fs::remove_all(m_dir);
        if (m_saved_ocio)
            setenv("OCIO", m_saved_ocio->c_str(), 1);
        else
            unsetenv("OCIO");
    }
    std::string path(const std::string& name) const { return (m_dir / name).string(); }

    fs::path m_dir;
    std::optional<std::string> m_saved_ocio;
};

Image flat_rgb(int w, int h, float value, bool alpha = false, float a = 1.0f) {
    Image image;
    image.allocate(w, h,
                   alpha ? std::vector<std::string>{"R", "G", "B", "A"}
                         : std::vector<std::string>{"R", "G", "B"});
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            for (int c = 0; c < 3; ++c) image.at(x, y, c) = value;
            if (alpha) image.at(x, y, 3) = a;
        }
    return image;
}

/// The sRGB encoding (IEC 61966-2-1), written here only as the independent expectation.
double srgb_encode(double x) {
    return x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055;
}

TEST_F(OutputTest, ExrRoundTripKeepsChannelsValuesAndMetadata) {
    Image image;
    image.allocate(5, 3, {"R", "G", "B", "A", "Z", "N.x", "N.y", "N.z", "id"});
    for (size_t i = 0; i < image.pixels.size(); ++i)
        image.pixels[i] = std::ldexp(static_cast<float>(i) * 0.731f - 17.0f, (int(i) % 9) - 4);
    image.metadata["tress:commandline"] = "tress render scene.rib -o out.exr";
    image.metadata["tress:rendertime"] = "12.5";
    image.metadata["tress:statistics"] = R"({"grids": 42, "rays": {"shadow": 1000}})";
    const std::string file = path("round.exr");
    ASSERT_EQ(write_image(image, file, {}), std::nullopt);

    Image back;
    ASSERT_EQ(read_image(file, back), std::nullopt);
    EXPECT_EQ(back.width, 5);
    EXPECT_EQ(back.height, 3);
    EXPECT_EQ(back.channels, image.channels);
    EXPECT_EQ(back.pixels, image.pixels);  // 32-bit float: bit exact
    for (const auto& [key, value] : image.metadata) EXPECT_EQ(back.metadata[key], value) << key;
    EXPECT_EQ(back.metadata.count("tress:channels"), 0u);  // internal, consumed by read_image

    // Without our channel-order record the file's own order is used, with the same values.
    auto in = OIIO::ImageInput::open(file);
    ASSERT_TRUE(in);
    const std::vector<std::string> file_order = in->spec().channelnames;
    EXPECT_NE(file_order, image.channels);  // EXR does reorder; the record is needed
}

TEST_F(OutputTest, ExrHalfStoresHalfPrecision) {
    Image image = flat_rgb(2, 2, 0.1f);
    OutputOptions options;
    options.exr_half = true;
    const std::string file = path("half.exr");
    ASSERT_EQ(write_image(image, file, options), std::nullopt);
    auto in = OIIO::ImageInput::open(file);
    ASSERT_TRUE(in);
    EXPECT_EQ(in->spec().format, OIIO::TypeDesc::HALF);
    Image back;
    ASSERT_EQ(read_image(file, back), std::nullopt);
    EXPECT_NE(back.pixels[0], 0.1f);                    // rounded to half...
    EXPECT_NEAR(back.pixels[0], 0.1f, 0.1f * 0x1p-11);  // ...within half's precision
}

TEST_F(OutputTest, PngOfMiddleGreyIsTheStandardViewCode) {
    OutputOptions options;
    options.dither = false;
    const std::string file = path("grey.png");
    ASSERT_EQ(write_image(flat_rgb(4, 4, 0.18f), file, options), std::nullopt);
    Image back;
    ASSERT_EQ(read_image(file, back), std::nullopt);
    ASSERT_EQ(back.channel_count(), 3);
    const double expected = std::round(srgb_encode(0.18) * 255.0);
    EXPECT_EQ(expected, 118.0);
    for (float v : back.pixels) EXPECT_FLOAT_EQ(v * 255.0f, 118.0f);
}

TEST_F(OutputTest, PngCoversBlackWhiteAndTheLinearToe) {
    OutputOptions options;
    options.dither = false;
    Image image;
    image.allocate(3, 1, {"R", "G", "B"});
    const float values[3] = {0.0f, 1.0f, 0.002f};
    for (int x = 0; x < 3; ++x)
        for (int c = 0; c < 3; ++c) image.at(x, 0, c) = values[x];
    const std::string file = path("ramp.png");
    ASSERT_EQ(write_image(image, file, options), std::nullopt);
    Image back;
    ASSERT_EQ(read_image(file, back), std::nullopt);
    EXPECT_FLOAT_EQ(back.at(0, 0, 0) * 255.0f, 0.0f);
    EXPECT_FLOAT_EQ(back.at(1, 0, 0) * 255.0f, 255.0f);
    EXPECT_FLOAT_EQ(back.at(2, 0, 0) * 255.0f, std::round(12.92 * 0.002 * 255.0));  // 7
}

TEST_F(OutputTest, DitherIsUnbiasedAndDeterministic) {
    const std::string a = path("dither_a.png"), b = path("dither_b.png");
    ASSERT_EQ(write_image(flat_rgb(64, 64, 0.18f), a, {}), std::nullopt);
    ASSERT_EQ(write_image(flat_rgb(64, 64, 0.18f), b, {}), std::nullopt);
    Image ia, ib;
    ASSERT_EQ(read_image(a, ia), std::nullopt);
    ASSERT_EQ(read_image(b, ib), std::nullopt);
    EXPECT_EQ(ia.pixels, ib.pixels);
    double sum = 0.0;
    int low = 0;
    for (float v : ia.pixels) {
        const float code = std::round(v * 255.0f);
        ASSERT_TRUE(code == 117.0f || code == 118.0f) << code;
        low += code == 117.0f;
        sum += code;
    }
    // The exact code value is 117.64; the mean of 12288 dithered values has sigma ~0.004.
    EXPECT_NEAR(sum / ia.pixels.size(), srgb_encode(0.18) * 255.0, 0.02);
    EXPECT_GT(low, 0);
}

TEST_F(OutputTest, RawViewAndSixteenBitTiff) {
    OutputOptions options;
    options.dither = false;
    options.view = "Raw";
    const std::string png = path("raw.png");
    ASSERT_EQ(write_image(flat_rgb(2, 2, 0.18f), png, options), std::nullopt);
    Image back;
    ASSERT_EQ(read_image(png, back), std::nullopt);
    EXPECT_FLOAT_EQ(back.pixels[0] * 255.0f, 46.0f);  // round(0.18 * 255)

    options.view.clear();
    const std::string tif = path("grey.tif");
    ASSERT_EQ(write_image(flat_rgb(2, 2, 0.18f), tif, options), std::nullopt);
    auto in = OIIO::ImageInput::open(tif);
    ASSERT_TRUE(in);
    EXPECT_EQ(in->spec().format, OIIO::TypeDesc::UINT16);
    ASSERT_EQ(read_image(tif, back), std::nullopt);
    EXPECT_FLOAT_EQ(std::round(back.pixels[0] * 65535.0f), std::round(srgb_encode(0.18) * 65535.0));
}

TEST_F(OutputTest, PremultipliedAlphaIsUnpremultipliedForPng) {
    OutputOptions options;
    options.dither = false;
    const std::string file = path("alpha.png");
    ASSERT_EQ(write_image(flat_rgb(2, 2, 0.09f, true, 0.5f), file, options), std::nullopt);
    Image back;
    ASSERT_EQ(read_image(file, back), std::nullopt);
    ASSERT_EQ(back.channel_count(), 4);
    // read_image premultiplies again (the Image convention); OIIO does it on the 8-bit codes:
    // round(118 * 128 / 255) = 59.
    EXPECT_FLOAT_EQ(back.at(0, 0, 0) * 255.0f, 59.0f);
    EXPECT_FLOAT_EQ(back.at(0, 0, 3) * 255.0f, 128.0f);  // floor(127.5 + 0.5)

    // The file itself holds straight colour: the code of unpremultiplied 0.18.
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    auto in = OIIO::ImageInput::open(file, &config);
    ASSERT_TRUE(in);
    uint8_t codes[2 * 4] = {};  // one scanline of the 2x2 image
    ASSERT_TRUE(in->read_scanline(0, 0, OIIO::TypeDesc::UINT8, codes));
    EXPECT_EQ(codes[0], 118);
    EXPECT_EQ(codes[3], 128);
}

TEST_F(OutputTest, OcioEnvironmentOverridesAndOptionOverridesEnvironment) {
    // A config whose default view is an identity, so the output tells which config was used.
    const std::string config = path("identity.ocio");
    std::ofstream(config) << R"(ocio_profile_version: 2.1
roles: {default: lin, scene_linear: lin, reference: lin, data: lin}
file_rules:
  - !<Rule> {name: Default, colorspace: default}
displays:
  plain:
    - !<View> {name: Identity, colorspace: lin}
colorspaces:
  - !<ColorSpace> {name: lin, isdata: false}
)";
    OutputOptions options;
    options.dither = false;
    const auto code_of = [&](const std::string& name) {
        const std::string file = path(name);
        const auto err = write_image(flat_rgb(1, 1, 0.18f), file, options);
        EXPECT_EQ(err, std::nullopt);
        Image back;
        EXPECT_EQ(read_image(file, back), std::nullopt);
        return back.pixels.empty() ? -1.0f : std::round(back.pixels[0] * 255.0f);
    };
    EXPECT_EQ(code_of("shipped.png"), 118.0f);
    setenv("OCIO", config.c_str(), 1);
    EXPECT_EQ(resolve_ocio_config(options).second, "$OCIO");
    EXPECT_EQ(code_of("env.png"), 46.0f);
    options.ocio_config = TRESS_SOURCE_DIR "/docs/ocio/config.ocio";
    EXPECT_EQ(resolve_ocio_config(options).second, "option");
    EXPECT_EQ(code_of("option.png"), 118.0f);
}

TEST_F(OutputTest, BadConfigsDisplaysAndViewsAreClearErrors) {
    const std::string file = path("x.png");
    const std::string missing = path("missing.ocio");
    setenv("OCIO", missing.c_str(), 1);
    auto err = write_image(flat_rgb(1, 1, 0.5f), file, {});
    ASSERT_TRUE(err);
    EXPECT_NE(err->find("cannot write '" + file + "'"), std::string::npos) << *err;
    EXPECT_NE(err->find("OCIO config '" + missing + "' (from $OCIO)"), std::string::npos) << *err;
    EXPECT_FALSE(fs::exists(file));

    OutputOptions options;
    options.ocio_config = missing;
    err = write_image(flat_rgb(1, 1, 0.5f), file, options);
    ASSERT_TRUE(err);
    EXPECT_NE(err->find("(from option)"), std::string::npos) << *err;
    unsetenv("OCIO");

    options = {};
    options.view = "Filmic Deluxe";
    err = write_image(flat_rgb(1, 1, 0.5f), file, options);
    ASSERT_TRUE(err);
    EXPECT_NE(err->find("display 'sRGB' has no view 'Filmic Deluxe' (views: Standard, Raw)"),
              std::string::npos)
        << *err;
    options = {};
    options.display = "P3";
    err = write_image(flat_rgb(1, 1, 0.5f), file, options);
    ASSERT_TRUE(err);
    EXPECT_NE(err->find("no display 'P3' (displays: sRGB)"), std::string::npos) << *err;
}

TEST_F(OutputTest, UnwritableUnknownAndUnreadableFilesAreErrorsNamingTheFile) {
    for (const char* name : {"/nonexistent-tress-dir/out.exr", "/nonexistent-tress-dir/out.png"}) {
        const auto err = write_image(flat_rgb(2, 2, 0.5f), name, {});
        ASSERT_TRUE(err) << name;
        EXPECT_NE(err->find(std::string("cannot write '") + name + "'"), std::string::npos) << *err;
    }
    auto err = write_image(flat_rgb(2, 2, 0.5f), path("out.bmpx"), {});
    ASSERT_TRUE(err);
    EXPECT_NE(err->find("unknown image extension '.bmpx'"), std::string::npos) << *err;

    Image two_channels;
    two_channels.allocate(1, 1, {"u", "v"});
    err = write_image(two_channels, path("uv.png"), {});
    ASSERT_TRUE(err);
    EXPECT_NE(err->find("no R, G, B channels (has u, v)"), std::string::npos) << *err;

    Image image = flat_rgb(1, 1, 0.5f);
    const std::string missing = path("missing.exr");
    err = read_image(missing, image);
    ASSERT_TRUE(err);
    EXPECT_NE(err->find("cannot read '" + missing + "'"), std::string::npos) << *err;
    EXPECT_TRUE(image.pixels.empty());

    const std::string junk = path("junk.exr");
    std::ofstream(junk) << "this is not an image";
    err = read_image(junk, image);
    ASSERT_TRUE(err);
    EXPECT_NE(err->find("cannot read '" + junk + "'"), std::string::npos) << *err;
}

}  // namespace
}  // namespace tress
