#include "reyes/util/check.h"

#include <cstdio>
#include <cstdlib>

namespace tress {

namespace {
thread_local CheckContextScope* t_context = nullptr;
}

CheckContextScope::CheckContextScope(std::string what)
    : m_what(std::move(what)), m_previous(t_context) {
    t_context = this;
}

CheckContextScope::~CheckContextScope() { t_context = m_previous; }

std::string current_check_context() {
    std::string out;
    for (const CheckContextScope* s = t_context; s; s = s->m_previous)
        out = s->m_what + (out.empty() ? "" : ", " + out);
    return out;
}

void check_failed(const char* file, int line, const std::string& what) {
    const std::string context = current_check_context();
    std::fprintf(stderr, "%s:%d: internal error: check failed: %s%s%s\n", file, line, what.c_str(),
                 context.empty() ? "" : " while ", context.c_str());
    std::abort();
}

}  // namespace tress
