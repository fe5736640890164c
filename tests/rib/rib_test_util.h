// Shared helpers for the RIB tests: a handler that records requests, a quiet Diagnostics, and
// compact printing of requests so two parses can be compared.
#pragma once

#include <fmt/format.h>

#include <string>
#include <vector>

#include "reyes/rib/reader.h"

namespace tress::rib::test {

struct Recorder : RequestHandler {
    std::vector<Request> requests;
    void handle(const Request& r) override { requests.push_back(r); }
    std::vector<std::string> names() const {
        std::vector<std::string> out;
        for (const Request& r : requests) out.push_back(r.name);
        return out;
    }
};

/// A Diagnostics that stores but never prints.
struct Quiet : Diagnostics {
    Quiet() { set_print(false); }
};

/// Every diagnostic, as printed, in order.
inline std::vector<std::string> messages(const Diagnostics& d) {
    std::vector<std::string> out;
    for (const Diagnostic& m : d.all()) out.push_back(m.str());
    return out;
}

/// A request in one line: name, args and params with declarations and values.
inline std::string dump(const Request& r) {
    std::string s = r.name;
    for (const Arg& a : r.args) {
        s += fmt::format(" {}:", static_cast<int>(a.kind));
        for (float f : a.numbers) s += fmt::format("{},", f);
        for (const std::string& t : a.strings) s += fmt::format("\"{}\",", t);
    }
    for (const Param& p : r.params.all()) {
        s += fmt::format(" {}({}{}{})=", p.decl.name, describe(p.decl), p.decl.inferred ? "?" : "",
                         "");
        for (float f : p.floats) s += fmt::format("{} ", f);
        for (int i : p.ints) s += fmt::format("i{} ", i);
        for (const std::string& t : p.strings) s += fmt::format("\"{}\" ", t);
    }
    return s;
}

inline std::vector<std::string> dump_all(const std::vector<Request>& rs) {
    std::vector<std::string> out;
    for (const Request& r : rs) out.push_back(dump(r));
    return out;
}

inline std::string data_path(const std::string& name) {
    return std::string(TRESS_TEST_DATA) + "/rib/data/" + name;
}

}  // namespace tress::rib::test
