#include "reyes/primitive.h"

#include "reyes/util/hash.h"

namespace tress {

uint64_t Primitive::child_id(int i) const { return hash_combine({m_id, static_cast<uint64_t>(i) + 1}); }

}  // namespace tress
