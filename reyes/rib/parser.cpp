// RIB request parsing against the signature table, with error recovery at request boundaries.
#include "reyes/rib/parser.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>

namespace tress::rib {

namespace {

const char* kind_name(ArgKind kind) {
    switch (kind) {
        case ArgKind::number:
            return "a number";
        case ArgKind::string:
            return "a string";
        case ArgKind::number_array:
            return "an array of numbers";
        case ArgKind::string_array:
            return "an array of strings";
        case ArgKind::fixed_numbers:
            return "numbers";
        case ArgKind::handle:
            return "a number or a string";
        case ArgKind::basis:
            return "a basis name or a 16-number matrix";
    }
    return "?";
}

bool integral(double d, int& out) {
    if (std::trunc(d) != d || std::fabs(d) > std::numeric_limits<int>::max()) return false;
    out = static_cast<int>(d);
    return true;
}

std::string arg_names(const Signature& sig) {
    std::string s;
    for (const ArgSpec& a : sig.args) {
        if (!s.empty()) s += ' ';
        s += a.name;
    }
    return s;
}

}  // namespace

// Where read_array and read_value put values; ints is filled for integral numbers when wanted.
struct Parser::Values {
    std::vector<float>& floats;
    std::vector<std::string>& strings;
    std::vector<int>* ints = nullptr;
    bool all_integral = true;
    double first_fraction = 0.0;  // the first number that is not a whole number

    void add(double d) {
        floats.push_back(static_cast<float>(d));
        if (!ints) return;
        int i = 0;
        if (integral(d, i)) {
            ints->push_back(i);
        } else if (all_integral) {
            all_integral = false;
            first_fraction = d;
        }
    }
    void reserve(size_t n) {
        floats.reserve(floats.size() + n);
        if (ints) ints->reserve(ints->size() + n);
    }
    void add(const float* f, size_t n) {
        for (size_t i = 0; i < n; ++i) add(static_cast<double>(f[i]));
    }
};

Parser::Parser(Lexer& lexer, const DeclarationTable& declarations, Diagnostics& diagnostics)
    : m_lexer(lexer), m_declarations(declarations), m_diagnostics(diagnostics) {
    advance();
}

void Parser::error(const Token& at, std::string message) {
    error(m_lexer.loc(at), std::move(message));
}

void Parser::error(const SourceLoc& at, std::string message) {
    m_diagnostics.error(at, m_request, std::move(message));
}

bool Parser::at_request_end() const {
    // A lexical error where a new request could start ends the request before it: the
    // request is complete and the error is reported as outside it.
    return token().type == TokenType::name || token().type == TokenType::end ||
           token().type == TokenType::error;
}

void Parser::report(const Token& t) {
    error(t, std::string(t.text));
}

void Parser::skip_to_request() {
    for (;;) {
        const TokenType type = token().type;
        if (type == TokenType::name || type == TokenType::end) return;
        if (type == TokenType::error) report(token());  // every error, even in skipped text
        advance();
    }
}

bool Parser::next(Request& out) {
    for (;;) {
        m_request.clear();
        const Token& t = token();
        if (t.type == TokenType::end) return false;
        if (t.type == TokenType::error) {
            report(t);
            advance();
            skip_to_request();
            continue;
        }
        if (t.type != TokenType::name) {
            error(t, fmt::format("expected a request name, found {}", describe(t)));
            advance();
            skip_to_request();
            continue;
        }
        const Signature* sig = find_signature(t.text);
        if (!sig) {
            const std::string name(t.text);
            m_diagnostics.warning_once("unknown request " + name, m_lexer.loc(t), name,
                                       fmt::format("unknown request '{}' (skipped)", name));
            advance();
            skip_to_request();
            continue;
        }
        m_request = std::string(t.text);
        out.name = m_request;
        out.loc = m_lexer.loc(t);
        out.args.clear();
        out.params.clear();
        advance();
        if (parse_args(*sig, out)) {
            if (sig->params) {
                if (parse_params(out)) return true;
            } else if (at_request_end()) {
                return true;
            } else {
                error(token(), fmt::format("unexpected {} after the arguments", describe(token())));
            }
        }
        skip_to_request();
    }
}

bool Parser::read_array(Values& out) {
    const Token open = token();
    bool numbers = false;
    bool strings = false;
    // After the first values, room for the rest at the bytes per value seen so far (and an
    // eighth more), so a large array is written once instead of copied as it grows. The lexer
    // sees only its window: while the ']' is beyond it, the estimate is a lower bound, so it is
    // made again whenever the room runs out, at least doubling it (a bounded number of copies;
    // with the ']' in sight, at least half as much again).
    constexpr size_t k_sample = 64;
    const size_t start = m_lexer.offset();
    bool sampled = false;
    advance();
    for (;;) {
        const Token& t = token();
        switch (t.type) {
            case TokenType::array_end:
                advance();
                return true;
            case TokenType::number:
            case TokenType::float_array:
                if (strings) {
                    error(t, fmt::format("array mixes strings and numbers ({})", describe(t)));
                    return false;
                }
                numbers = true;
                if (t.type == TokenType::number) {
                    out.add(t.number);
                } else {
                    out.add(t.floats, t.float_count);
                }
                if (out.floats.size() >= k_sample &&
                    (!sampled || out.floats.size() == out.floats.capacity())) {
                    const bool sampled_once = sampled;
                    sampled = true;
                    const size_t n = out.floats.size();
                    const size_t used = m_lexer.offset() - start;
                    bool exact = false;
                    const size_t rest = m_lexer.bytes_before_bracket(&exact);
                    size_t more = rest / std::max<size_t>(used / n, 1) * 9 / 8 + 16;
                    // Growth by a fixed factor at least, whatever the estimate.
                    if (sampled_once) more = std::max(more, exact ? n / 2 : n);
                    out.reserve(more);
                }
                break;
            case TokenType::string:
                if (numbers) {
                    error(t, fmt::format("array mixes numbers and strings ({})", describe(t)));
                    return false;
                }
                strings = true;
                out.strings.emplace_back(t.text);
                break;
            case TokenType::array_begin:
                error(t, "nested '[' inside an array");
                return false;
            case TokenType::error:
                report(t);
                advance();
                return false;
            case TokenType::name:
            case TokenType::end:
                error(t, fmt::format("missing ']' for the array opened at {}:{} (found {})",
                                     open.line, open.column, describe(t)));
                return false;
        }
        advance();
    }
}

bool Parser::parse_arg(const ArgSpec& spec, Arg& arg) {
    const Token first = token();  // a copy: token() changes as we advance
    arg.loc = m_lexer.loc(first);
    if (first.type == TokenType::error) {
        report(first);
        advance();
        return false;
    }
    auto wrong = [&](const std::string& found) {
        error(arg.loc, fmt::format("argument '{}' must be {}, found {}", spec.name,
                                   kind_name(spec.kind), found));
        return false;
    };
    if (first.type == TokenType::array_begin || first.type == TokenType::float_array) {
        Values values{arg.numbers, arg.strings, &arg.ints};
        if (first.type == TokenType::array_begin) {
            if (!read_array(values)) return false;
        } else {
            values.add(first.floats, first.float_count);
            advance();
        }
        if (!values.all_integral) arg.ints.clear();
        const size_t n = arg.numbers.size() + arg.strings.size();
        const std::string found =
            n == 0 ? "an empty array"
                   : fmt::format("an array of {} {}{}", n,
                                 arg.strings.empty() ? "number" : "string", n == 1 ? "" : "s");
        const bool numbers = arg.strings.empty();
        const bool strings = arg.numbers.empty();
        switch (spec.kind) {
            case ArgKind::number:
                if (!numbers || n != 1) return wrong(found);
                arg.kind = Arg::Kind::number;
                return true;
            case ArgKind::string:
                if (!strings || n != 1) return wrong(found);
                arg.kind = Arg::Kind::string;
                return true;
            case ArgKind::handle:
                if (n != 1) return wrong(found);
                arg.kind = numbers ? Arg::Kind::number : Arg::Kind::string;
                return true;
            case ArgKind::number_array:
                if (!numbers) return wrong(found);
                arg.kind = Arg::Kind::number_array;
                return true;
            case ArgKind::string_array:
                if (!strings) return wrong(found);
                arg.kind = Arg::Kind::string_array;
                return true;
            case ArgKind::fixed_numbers:
            case ArgKind::basis: {
                const size_t want =
                    spec.kind == ArgKind::basis ? 16 : static_cast<size_t>(spec.count);
                if (!numbers || n != want) {
                    error(arg.loc, fmt::format("argument '{}' must be {} numbers, found {}",
                                               spec.name, want, found));
                    return false;
                }
                arg.kind = Arg::Kind::number_array;
                return true;
            }
        }
        return false;
    }
    // A single bare token.
    switch (spec.kind) {
        case ArgKind::number:
            if (first.type != TokenType::number) return wrong(describe(first));
            arg.kind = Arg::Kind::number;
            arg.numbers.push_back(static_cast<float>(first.number));
            advance();
            return true;
        case ArgKind::string:
        case ArgKind::string_array:
        case ArgKind::basis:
            if (first.type != TokenType::string) return wrong(describe(first));
            arg.kind =
                spec.kind == ArgKind::string_array ? Arg::Kind::string_array : Arg::Kind::string;
            arg.strings.emplace_back(first.text);
            advance();
            return true;
        case ArgKind::handle:
            if (first.type == TokenType::number) {
                arg.kind = Arg::Kind::number;
                arg.numbers.push_back(static_cast<float>(first.number));
            } else if (first.type == TokenType::string) {
                arg.kind = Arg::Kind::string;
                arg.strings.emplace_back(first.text);
            } else {
                return wrong(describe(first));
            }
            advance();
            return true;
        case ArgKind::number_array:
            return wrong(describe(first));
        case ArgKind::fixed_numbers: {
            // Bare numbers: exactly `count` of them.
            arg.kind = Arg::Kind::number_array;
            for (int i = 0; i < spec.count; ++i) {
                const Token& v = token();
                if (v.type == TokenType::error) {
                    report(v);
                    advance();
                    return false;
                }
                if (v.type != TokenType::number) {
                    error(v, fmt::format("argument '{}' must be {} numbers, found {} then {}",
                                         spec.name, spec.count, i, describe(v)));
                    return false;
                }
                arg.numbers.push_back(static_cast<float>(v.number));
                advance();
            }
            return true;
        }
    }
    return false;
}

bool Parser::parse_args(const Signature& sig, Request& out) {
    const size_t required = sig.required_count();
    for (size_t i = 0; i < sig.args.size(); ++i) {
        const ArgSpec& spec = sig.args[i];
        const Token& t = token();
        if (spec.optional) {
            // An optional argument is absent when the next token cannot start it.
            const bool array_start =
                t.type == TokenType::array_begin || t.type == TokenType::float_array;
            const bool present = spec.kind == ArgKind::number
                                     ? t.type == TokenType::number || array_start
                                     : array_start;
            if (!present) return true;
        } else if (t.type == TokenType::name || t.type == TokenType::end) {
            error(out.loc, fmt::format("too few arguments: expected {}{} ({}), found {}",
                                       required < sig.args.size() ? "at least " : "", required,
                                       arg_names(sig), i));
            return false;
        }
        Arg& arg = out.args.emplace_back();
        if (!parse_arg(spec, arg)) return false;
    }
    return true;
}

bool Parser::parse_params(Request& out) {
    while (!at_request_end()) {
        const Token& t = token();
        if (t.type != TokenType::string) {
            error(t, fmt::format("expected a parameter name (a string), found {}", describe(t)));
            return false;
        }
        if (!parse_param(out)) return false;
    }
    return true;
}

bool Parser::parse_param(Request& out) {
    Param param;
    const std::string token_text(token().text);
    param.loc = m_lexer.loc(token());
    if (looks_like_inline_declaration(token_text)) {
        std::string why;
        if (!parse_declaration(token_text, true, param.decl, why)) {
            error(param.loc, fmt::format("bad inline declaration \"{}\": {}", token_text, why));
            return false;
        }
    } else if (const Declaration* d = m_declarations.find(token_text)) {
        param.decl = *d;
    } else {
        param.decl.name = token_text;
        param.decl.inferred = true;
    }
    advance();
    const Token& v = token();
    const bool integer = param.decl.type == ValueType::integer;
    Values values{param.floats, param.strings, integer ? &param.ints : nullptr};
    switch (v.type) {
        case TokenType::array_begin:
            if (!read_array(values)) return false;
            break;
        case TokenType::float_array:
            values.add(v.floats, v.float_count);
            advance();
            break;
        case TokenType::number:
            values.add(v.number);
            advance();
            break;
        case TokenType::string:
            param.strings.emplace_back(v.text);
            advance();
            break;
        case TokenType::error:
            report(v);
            advance();
            return false;
        default:
            error(param.loc, fmt::format("parameter \"{}\" has no value (found {})",
                                         param.decl.name, describe(v)));
            return false;
    }
    if (param.decl.inferred && !param.strings.empty()) param.decl.type = ValueType::string;
    const bool is_string = param.decl.type == ValueType::string;
    if (is_string && !param.floats.empty()) {
        error(param.loc, fmt::format("parameter \"{}\" is a {} but was given numbers",
                                     param.decl.name, describe(param.decl)));
        return false;
    }
    if (!is_string && !param.strings.empty()) {
        error(param.loc, fmt::format("parameter \"{}\" is a {} but was given strings",
                                     param.decl.name, describe(param.decl)));
        return false;
    }
    if (integer && !values.all_integral) {
        error(param.loc, fmt::format("parameter \"{}\" is an integer but was given {}",
                                     param.decl.name, values.first_fraction));
        return false;
    }
    const size_t per = static_cast<size_t>(param.decl.floats_per_element());
    if (param.value_count() % per != 0) {
        error(param.loc,
              fmt::format("parameter \"{}\" ({}) has {} values, not a multiple of {}",
                          param.decl.name, describe(param.decl), param.value_count(), per));
        return false;
    }
    out.params.add(std::move(param));
    return true;
}

}  // namespace tress::rib
