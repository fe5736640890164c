// Always-on checks for programmer errors (never for user input, which gets a located diagnostic).
// A failed check prints the condition, both values where given, the current shading context set
// with CheckContextScope, and aborts.
#pragma once

#include <fmt/format.h>

#include <string>

namespace tress {

[[noreturn]] void check_failed(const char* file, int line, const std::string& what);

/// Describes what the current thread is doing (bucket, grid, vertex) for check failures.
class CheckContextScope {
public:
    explicit CheckContextScope(std::string what);
    ~CheckContextScope();
    CheckContextScope(const CheckContextScope&) = delete;
    CheckContextScope& operator=(const CheckContextScope&) = delete;

private:
    std::string m_what;
    CheckContextScope* m_previous;
    friend std::string current_check_context();
};

std::string current_check_context();

}  // namespace tress

#define TRESS_CHECK(cond)                                                  \
    do {                                                                   \
        if (!(cond)) ::tress::check_failed(__FILE__, __LINE__, #cond);     \
    } while (false)

#define TRESS_CHECK_OP(a, op, b)                                                              \
    do {                                                                                      \
        const auto& tress_a_ = (a);                                                           \
        const auto& tress_b_ = (b);                                                           \
        if (!(tress_a_ op tress_b_))                                                          \
            ::tress::check_failed(__FILE__, __LINE__,                                         \
                                  fmt::format("{} {} {} ({} vs {})", #a, #op, #b, tress_a_,   \
                                              tress_b_));                                     \
    } while (false)

#define TRESS_CHECK_EQ(a, b) TRESS_CHECK_OP(a, ==, b)
#define TRESS_CHECK_LT(a, b) TRESS_CHECK_OP(a, <, b)
#define TRESS_CHECK_LE(a, b) TRESS_CHECK_OP(a, <=, b)
#define TRESS_CHECK_GE(a, b) TRESS_CHECK_OP(a, >=, b)

#ifdef NDEBUG
#define TRESS_DCHECK(cond) \
    do {                   \
    } while (false)
#else
#define TRESS_DCHECK(cond) TRESS_CHECK(cond)
#endif
