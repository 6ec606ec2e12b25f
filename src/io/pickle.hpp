// A reader of the small Python pickles that PyTables stores as HDF5 attributes (pandas'
// `non_index_axes`, `values_block_K_kind`, `index_cols`, ...): protocol 0 text pickles, and
// the protocol 1-4 opcodes for the same kinds of values, so a file written by another Python
// reads too. Only data opcodes are accepted (None, bool, int, float, str, bytes, list, tuple,
// dict); GLOBAL/REDUCE and friends (which would build arbitrary objects) are a FormatError,
// as are truncated input, a stack underflow and a memo reference that was never stored.
// Loops are bounded by the input length and nesting is limited, so damaged bytes never hang.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace quadmotion::io::detail {

struct PyValue {
  enum class Kind { kNone, kBool, kInt, kFloat, kStr, kList, kTuple, kDict };
  Kind kind = Kind::kNone;
  int64_t i = 0;   // kBool, kInt
  double f = 0.0;  // kFloat
  std::string s;   // kStr (UTF-8; bytes objects too)
  // kList, kTuple: the items; kDict: keys and values alternating.
  std::vector<std::shared_ptr<PyValue>> items;

  bool is_sequence() const { return kind == Kind::kList || kind == Kind::kTuple; }
};

// Parses one pickle; `what` names the source in error messages (file and attribute).
std::shared_ptr<PyValue> unpickle(std::string_view bytes, const std::string& what);

}  // namespace quadmotion::io::detail
