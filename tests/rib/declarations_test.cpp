// Parameter declarations: the inline form, Declare, the predeclared RISpec table, inferred
// types for undeclared names, and the typed look-ups of ParamList.
#include <gtest/gtest.h>

#include "rib_test_util.h"

namespace tress::rib {
namespace {

using test::Recorder;

Declaration parsed(std::string_view text) {
    Declaration d;
    std::string why;
    EXPECT_TRUE(parse_declaration(text, true, d, why)) << text << ": " << why;
    return d;
}

TEST(RibDeclarations, InlineForms) {
    Declaration d = parsed("uniform float width");
    EXPECT_EQ(d.storage, StorageClass::uniform);
    EXPECT_EQ(d.type, ValueType::float_);
    EXPECT_EQ(d.name, "width");
    d = parsed("vertex point P");
    EXPECT_EQ(d.storage, StorageClass::vertex);
    EXPECT_EQ(d.floats_per_element(), 3);
    d = parsed("constant float constantwidth");
    EXPECT_EQ(d.storage, StorageClass::constant);
    d = parsed("facevarying float[2] st");
    EXPECT_EQ(d.storage, StorageClass::facevarying);
    EXPECT_EQ(d.array_size, 2);
    EXPECT_EQ(d.floats_per_element(), 2);
    EXPECT_EQ(d.name, "st");
    d = parsed("color colorR");  // class defaults to uniform
    EXPECT_EQ(d.storage, StorageClass::uniform);
    EXPECT_EQ(d.type, ValueType::color);
    d = parsed("varying  hpoint [ 3 ]  Pw3");
    EXPECT_EQ(d.floats_per_element(), 12);
    EXPECT_EQ(parsed("int maxdepth").type, ValueType::integer);
    EXPECT_EQ(parsed("facevertex matrix m").floats_per_element(), 16);
    EXPECT_EQ(parsed("string user:name").name, "user:name");
    EXPECT_EQ(describe(parsed("facevarying float[2] st")), "facevarying float[2]");
    // RenderMan RIS connections: the value is a "node:output" string.
    d = parsed("reference color diffuseColor");
    EXPECT_TRUE(d.reference);
    EXPECT_EQ(d.type, ValueType::string);
    EXPECT_EQ(d.referenced, ValueType::color);
    EXPECT_EQ(d.floats_per_element(), 1);
}

TEST(RibDeclarations, BadDeclarations) {
    const std::pair<const char*, const char*> cases[] = {
        {"uniform flaot x", "unknown type 'flaot'"},
        {"uniform", "missing type"},
        {"float[0] x", "bad array size (expected '[n]' with n >= 1)"},
        {"float[2 x", "bad array size (expected '[n]' with n >= 1)"},
        {"float", "missing parameter name"},
        {"float a b", "unexpected 'b'"},
    };
    for (const auto& [text, message] : cases) {
        Declaration d;
        std::string why;
        EXPECT_FALSE(parse_declaration(text, true, d, why)) << text;
        EXPECT_EQ(why, message) << text;
    }
    EXPECT_TRUE(looks_like_inline_declaration("uniform float x"));
    EXPECT_TRUE(looks_like_inline_declaration("float[2]x"));
    EXPECT_FALSE(looks_like_inline_declaration("width"));
}

TEST(RibDeclarations, PredeclaredTable) {
    const DeclarationTable table;
    struct Want {
        const char* name;
        StorageClass storage;
        ValueType type;
        int floats;
    };
    using S = StorageClass;
    using T = ValueType;
    for (const Want& w : {Want{"P", S::vertex, T::point, 3},
                          Want{"Pw", S::vertex, T::hpoint, 4},
                          Want{"Pz", S::vertex, T::float_, 1},
                          Want{"N", S::varying, T::normal, 3},
                          Want{"Np", S::uniform, T::normal, 3},
                          Want{"Cs", S::varying, T::color, 3},
                          Want{"Os", S::varying, T::color, 3},
                          Want{"s", S::varying, T::float_, 1},
                          Want{"t", S::varying, T::float_, 1},
                          Want{"st", S::varying, T::float_, 2},
                          Want{"width", S::varying, T::float_, 1},
                          Want{"constantwidth", S::constant, T::float_, 1},
                          Want{"intensity", S::uniform, T::float_, 1},
                          Want{"lightcolor", S::uniform, T::color, 3},
                          Want{"from", S::uniform, T::point, 3},
                          Want{"to", S::uniform, T::point, 3},
                          Want{"Ka", S::uniform, T::float_, 1},
                          Want{"Kd", S::uniform, T::float_, 1},
                          Want{"Ks", S::uniform, T::float_, 1},
                          Want{"roughness", S::uniform, T::float_, 1},
                          Want{"specularcolor", S::uniform, T::color, 3},
                          Want{"texturename", S::uniform, T::string, 1},
                          Want{"fov", S::uniform, T::float_, 1}}) {
        const Declaration* d = table.find(w.name);
        ASSERT_NE(d, nullptr) << w.name;
        EXPECT_EQ(d->storage, w.storage) << w.name;
        EXPECT_EQ(d->type, w.type) << w.name;
        EXPECT_EQ(d->floats_per_element(), w.floats) << w.name;
        EXPECT_FALSE(d->inferred);
    }
    EXPECT_EQ(table.find("p"), nullptr);
}

TEST(RibDeclarations, DeclareInlineAndInferredInARib) {
    test::Quiet d;
    Reader reader(d);
    Recorder rec;
    ASSERT_TRUE(reader.read_string(
        "Declare \"hairtint\" \"varying color\"\n"
        "Declare \"Kd\" \"uniform color\"\n"  // redeclares a predeclared name
        "Points \"P\" [0 0 0 1 1 1] \"hairtint\" [1 0 0 0 1 0] \"Kd\" [1 1 1]\n"
        "Points \"P\" [0 0 0] \"vertex float hairtint\" [0.5] \"foo\" [1 2] \"bar\" \"x\"\n"
        "Attribute \"user\" \"integer n\" [3 -4]\n",
        "decl.rib", rec))
        << testing::PrintToString(test::messages(d));
    ASSERT_EQ(rec.names(),
              (std::vector<std::string>{"Declare", "Declare", "Points", "Points", "Attribute"}));
    const ParamList& a = rec.requests[2].params;
    EXPECT_EQ(a.find("hairtint")->decl.storage, StorageClass::varying);
    EXPECT_EQ(a.find("hairtint")->element_count(), 2u);
    EXPECT_EQ(a.find("Kd")->decl.type, ValueType::color);
    const ParamList& b = rec.requests[3].params;
    // The inline declaration wins over Declare for this parameter only.
    EXPECT_EQ(b.find("hairtint")->decl.storage, StorageClass::vertex);
    EXPECT_EQ(b.find("hairtint")->decl.type, ValueType::float_);
    const Param* foo = b.find("foo");
    EXPECT_TRUE(foo->decl.inferred);
    EXPECT_EQ(foo->decl.storage, StorageClass::uniform);
    EXPECT_EQ(foo->decl.type, ValueType::float_);
    const Param* bar = b.find("bar");
    EXPECT_TRUE(bar->decl.inferred);
    EXPECT_EQ(bar->decl.type, ValueType::string);
    EXPECT_EQ(bar->loc.line, 4);
    EXPECT_EQ(bar->loc.column, 62);
    const Param* n = rec.requests[4].params.find("n");
    EXPECT_EQ(n->ints, (std::vector<int>{3, -4}));
    EXPECT_EQ(n->floats, (std::vector<float>{3, -4}));
}

TEST(RibDeclarations, ParamListGetters) {
    test::Quiet d;
    Reader reader(d);
    Recorder rec;
    ASSERT_TRUE(reader.read_string(
        "LightSource \"spotlight\" 1 \"intensity\" 2 \"tint\" [0.5] \"from\" [1 2 3]"
        " \"float n\" 4 \"float half\" 2.5 \"string s\" [\"a\" \"b\"] \"color c\" [1 0 0]",
        "p.rib", rec))
        << testing::PrintToString(test::messages(d));
    const ParamList& p = rec.requests.at(0).params;
    EXPECT_EQ(p.unused().size(), 7u);
    EXPECT_EQ(p.get_float("intensity"), 2.0f);
    EXPECT_EQ(p.get_color("tint"), Color3f(0.5f));  // one value replicated
    EXPECT_EQ(p.get_color("c"), Color3f(1, 0, 0));
    EXPECT_EQ(p.get_point("from"), Vec3f(1, 2, 3));
    EXPECT_EQ(p.get_int("n"), 4);                // an integral float is accepted
    EXPECT_EQ(p.get_int("half"), std::nullopt);  // but not a fraction
    EXPECT_EQ(p.get_string("s"), "a");
    EXPECT_EQ(p.get_string("intensity"), std::nullopt);
    EXPECT_EQ(p.get_float("missing"), std::nullopt);
    EXPECT_EQ(p.get_point("tint"), std::nullopt);  // too few values
    // Every parameter looked up above is now used.
    EXPECT_TRUE(p.unused().empty());
}

TEST(RibDeclarations, UnusedListsWhatWasNeverLookedUp) {
    test::Quiet d;
    Reader reader(d);
    Recorder rec;
    ASSERT_TRUE(
        reader.read_string("Surface \"plastic\" \"Kd\" 1 \"Ks\" 0.5 \"bogus\" 3", "u.rib", rec));
    const ParamList& p = rec.requests.at(0).params;
    p.get_float("Kd");
    p.find("Ks");
    const auto unused = p.unused();
    ASSERT_EQ(unused.size(), 1u);
    EXPECT_EQ(unused[0]->decl.name, "bogus");
}

}  // namespace
}  // namespace tress::rib
