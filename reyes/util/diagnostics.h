// Scene diagnostics with source locations. Every message about user input prints as
// `file:line:col: error: message [Request]`; warnings can be issued once per key (counted, not
// repeated) and `--strict` turns warnings into errors. Thread-safe: all members lock.
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace tress {

/// A position in a scene file: 1-based line and column. A default location has no file.
struct SourceLoc {
    std::shared_ptr<const std::string> file;
    int line = 0;
    int column = 0;

    bool valid() const { return file != nullptr; }
    std::string str() const;  ///< "file:line:col", or "<unknown>"
};

enum class Severity { warning, error };

struct Diagnostic {
    Severity severity;
    SourceLoc loc;
    std::string message;
    std::string request;  ///< the RIB request being read, or empty

    std::string str() const;  ///< "file:line:col: error: message [Request]"
};

/// Collects and prints diagnostics. Printing goes to stderr unless a sink is set (tests).
class Diagnostics {
public:
    Diagnostics();

    void error(const SourceLoc& loc, std::string_view request, std::string message);
    void warning(const SourceLoc& loc, std::string_view request, std::string message);
    /// Warns the first time `key` is seen; later occurrences are only counted.
    void warning_once(std::string_view key, const SourceLoc& loc, std::string_view request,
                      std::string message);

    /// With strict mode on, every warning is reported as an error.
    void set_strict(bool strict) { m_strict = strict; }
    bool strict() const { return m_strict; }
    /// When false, diagnostics are stored but not printed.
    void set_print(bool print) { m_print = print; }

    int error_count() const { return m_errors.load(); }
    int warning_count() const { return m_warnings.load(); }
    std::vector<Diagnostic> all() const;
    /// Warnings suppressed by warning_once, per key, for the end-of-run summary.
    std::vector<std::pair<std::string, int>> repeated() const;

private:
    void report(Diagnostic d);

    mutable std::mutex m_mutex;
    std::vector<Diagnostic> m_list;
    std::unordered_map<std::string, int> m_once;
    std::atomic<int> m_errors{0};
    std::atomic<int> m_warnings{0};
    bool m_strict = false;
    bool m_print = true;
};

}  // namespace tress
