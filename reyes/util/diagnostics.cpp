#include "reyes/util/diagnostics.h"

#include <fmt/format.h>

#include <cstdio>

namespace tress {

std::string SourceLoc::str() const {
    if (!file) return "<unknown>";
    return fmt::format("{}:{}:{}", *file, line, column);
}

std::string Diagnostic::str() const {
    std::string s = fmt::format("{}: {}: {}", loc.str(),
                                severity == Severity::error ? "error" : "warning", message);
    if (!request.empty()) s += fmt::format(" [{}]", request);
    return s;
}

Diagnostics::Diagnostics() = default;

void Diagnostics::report(Diagnostic d) {
    if (d.severity == Severity::warning && m_strict) d.severity = Severity::error;
    (d.severity == Severity::error ? m_errors : m_warnings)++;
    std::lock_guard lock(m_mutex);
    if (m_print) std::fprintf(stderr, "%s\n", d.str().c_str());
    m_list.push_back(std::move(d));
}

void Diagnostics::error(const SourceLoc& loc, std::string_view request, std::string message) {
    report({Severity::error, loc, std::move(message), std::string(request)});
}

void Diagnostics::warning(const SourceLoc& loc, std::string_view request, std::string message) {
    report({Severity::warning, loc, std::move(message), std::string(request)});
}

void Diagnostics::warning_once(std::string_view key, const SourceLoc& loc,
                               std::string_view request, std::string message) {
    {
        std::lock_guard lock(m_mutex);
        if (m_once[std::string(key)]++ > 0) return;
    }
    warning(loc, request, std::move(message));
}

std::vector<Diagnostic> Diagnostics::all() const {
    std::lock_guard lock(m_mutex);
    return m_list;
}

std::vector<std::pair<std::string, int>> Diagnostics::repeated() const {
    std::lock_guard lock(m_mutex);
    std::vector<std::pair<std::string, int>> out;
    for (const auto& [key, n] : m_once)
        if (n > 1) out.emplace_back(key, n - 1);
    return out;
}

}  // namespace tress
