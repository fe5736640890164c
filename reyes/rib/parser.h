// The RIB request parser: reads tokens from a Lexer and assembles Requests, validating every
// request's positional arguments against the signature table (signatures.h) and resolving each
// parameter's declaration (inline, Declare'd, predeclared or inferred from its values). Errors
// are reported with their location; after one the parser resynchronises at the next request name
// (RISpec 3.2 appendix C: "discard tokens up to the next request") so a run reports all of
// them. A request is everything up to the next request name; if any of it is wrong the whole
// request is dropped (a lexical error where the next request could start is reported on its
// own and does not drop the request before it). Unknown requests warn once per name and are
// skipped. Not thread-safe.
#pragma once

#include <vector>

#include "reyes/rib/declarations.h"
#include "reyes/rib/lexer.h"
#include "reyes/rib/request.h"
#include "reyes/rib/signatures.h"
#include "reyes/util/diagnostics.h"

namespace tress::rib {

class Parser {
  public:
    /// `declarations` is read for every parameter, so Declare requests handled between two
    /// calls of next() take effect for the following requests.
    Parser(Lexer& lexer, const DeclarationTable& declarations, Diagnostics& diagnostics);

    /// Parses the next well-formed request into `out`. Returns false at the end of the input.
    bool next(Request& out);

  private:
    struct Values;
    void advance() { m_lexer.next(); }
    const Token& token() const { return m_lexer.current(); }
    void skip_to_request();
    void report(const Token& error_token);
    void error(const Token& at, std::string message);
    void error(const SourceLoc& at, std::string message);
    bool at_request_end() const;
    bool read_array(Values& out);
    bool parse_arg(const ArgSpec& spec, Arg& out);
    bool parse_args(const Signature& sig, Request& out);
    bool parse_params(Request& out);
    bool parse_param(Request& out);

    Lexer& m_lexer;
    const DeclarationTable& m_declarations;
    Diagnostics& m_diagnostics;
    std::string m_request;  // name of the request being parsed
};

}  // namespace tress::rib
