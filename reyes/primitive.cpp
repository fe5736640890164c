#include "reyes/primitive.h"

#include "reyes/util/check.h"
#include "reyes/util/hash.h"

namespace tress {

void PieceStorage::reset() {
    if (m_object) m_object->~Primitive();
    m_object = nullptr;
}

const Primitive& Primitive::expand(const PieceRef& ref, PieceStorage& storage) const {
    (void)ref;
    (void)storage;
    // Only a primitive whose compact() describes pieces is ever asked to rebuild one.
    check_failed(__FILE__, __LINE__, "expand() on a primitive that makes no compact pieces");
}

uint64_t Primitive::child_id(int i) const { return hash_combine({m_id, static_cast<uint64_t>(i) + 1}); }

}  // namespace tress
