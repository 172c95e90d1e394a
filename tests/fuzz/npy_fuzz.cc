// .npy reader (common/npy): ParseNpy on arbitrary bytes must return an array whose data matches
// its shape and dtype, or a status; never crash.
#include <cstdlib>
#include <string>

#include "ilot/npy/npy.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  auto a = ilot::npy::ParseNpy("fuzz.npy", bytes);
  if (!a.ok()) return 0;
  const int item = ilot::npy::ItemSize(a->dtype);
  if (item == 0 || static_cast<int64_t>(a->data.size()) != a->Elements() * item ||
      a->shape.size() > ilot::npy::kMaxNpyDims)
    std::abort();
  // What is read back serialises again (the writer accepts everything the reader returns).
  if (!ilot::npy::SerializeNpy(a->dtype, a->shape, a->data.data()).ok()) std::abort();
  return 0;
}
