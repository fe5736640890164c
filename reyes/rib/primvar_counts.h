// How many elements each storage class needs for each geometric primitive (RISpec 3.2 sections
// 5.x and appendix "primitive variables"; table in research/reyes_rib.md section 2.2), and a
// checker that reports every parameter whose value count does not fit, plus the topology errors
// (index arrays shorter than their counts, curves whose vertex count does not fit the basis
// step) that make the counts undefined. Curves and bicubic patch meshes depend on the current
// Basis steps, which the caller (the scene builder, who tracks Basis) passes. Thread-safe.
#pragma once

#include <cstddef>
#include <optional>
#include <string_view>

#include "reyes/rib/request.h"
#include "reyes/util/diagnostics.h"

namespace tress::rib {

/// Expected element counts per storage class for one primitive request.
struct PrimvarCounts {
    size_t constant = 1;
    size_t uniform = 1;
    size_t varying = 1;
    size_t vertex = 1;
    size_t facevarying = 1;
    size_t facevertex = 1;
    size_t of(StorageClass storage) const;
};

/// The current u and v basis steps (Basis request; default bezier, step 3).
struct BasisSteps {
    int ustep = 3;
    int vstep = 3;
};

/// True for requests that create geometry with primitive variables.
bool is_primitive_request(std::string_view name);

/// The expected counts for a primitive request. nullopt when the request is not a primitive or
/// its topology is invalid (then every problem was reported as a located error).
std::optional<PrimvarCounts> primvar_counts(const Request& request, BasisSteps steps,
                                            Diagnostics& diagnostics);

/// Reports a located error for every parameter of a primitive request whose number of values
/// is not (count for its class) x (values per element), and for a missing "P". Returns true
/// when everything fits (always for requests that are not primitives).
bool check_primvar_counts(const Request& request, BasisSteps steps, Diagnostics& diagnostics);

}  // namespace tress::rib
