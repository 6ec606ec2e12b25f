// DeepLabCut .h5 files: pandas DataFrames written by PyTables, read with libhdf5.
//
// DeepLabCut stores its predictions under the key `df_with_missing` (labelled data under
// `keypoints` or `df_with_missing`), in one of pandas' two HDF5 layouts:
// - "table" (pandas_type frame_table): a compound dataset `<key>/table` with an `index`
//   field (int64 frame numbers) and `values_block_K` fields (arrays of float64). The column
//   MultiIndex is the pickled attribute `non_index_axes` of the group ([(1, [(scorer,
//   bodypart, coord), ...])], with an `individuals` level for multi-animal files), and the
//   columns of block K are the pickled `values_block_K_kind` attribute of the dataset.
// - "fixed" (pandas_type frame): `block0_values` (rows x columns float64), the column labels
//   as levels and codes (`block0_items_levelL` strings, `block0_items_labelL` integers) and
//   the row index `axis1` (or `axis1_levelL`/`axis1_labelL` for labelled images).
// The columns become the same Track2D as the CSV of the same predictions (read_dlc in
// keypoints2d.cpp), through dlc_columns_to_track.
#include <hdf5.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "io/dlc_columns.hpp"
#include "io/formats_internal.hpp"
#include "io/pickle.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"

namespace quadmotion::io {

namespace {

// Owns one HDF5 identifier and closes it with the matching function.
class Handle {
 public:
  Handle() = default;
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& o) noexcept : id_(o.id_), close_(o.close_) { o.id_ = -1; }
  Handle& operator=(Handle&& o) noexcept {
    std::swap(id_, o.id_);
    std::swap(close_, o.close_);
    return *this;
  }
  ~Handle() {
    if (id_ >= 0 && close_) close_(id_);
  }
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_ = -1;
  herr_t (*close_)(hid_t) = nullptr;
};

class H5File {
 public:
  H5File(const std::string& file) : file_(file) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors become FormatError, not stderr text
    if (H5Fis_hdf5(file.c_str()) <= 0) throw FormatError(file, "byte 0", "expected an HDF5 file signature");
    f_ = Handle(H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
    if (!f_.ok()) throw FormatError(file, "", "cannot open the HDF5 file");
  }
  hid_t id() const { return f_.get(); }
  const std::string& name() const { return file_; }

  bool exists(const std::string& path) const {
    // Each component must exist before H5Lexists may be asked about the next.
    size_t at = 0;
    while (at != std::string::npos) {
      at = path.find('/', at + 1);
      const std::string part = path.substr(0, at);
      if (H5Lexists(f_.get(), part.c_str(), H5P_DEFAULT) <= 0) return false;
    }
    return true;
  }

 private:
  std::string file_;
  Handle f_;
};

[[noreturn]] void fail(const std::string& file, const std::string& where, const std::string& what) {
  throw FormatError(file, where, what);
}

bool has_attr(hid_t obj, const char* name) { return H5Aexists(obj, name) > 0; }

// A string attribute (fixed or variable length; PyTables pickles are fixed-length strings).
std::string string_attr(const std::string& file, hid_t obj, const std::string& where, const char* name) {
  Handle a(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
  if (!a.ok()) fail(file, where, std::string("expected the attribute ") + name);
  Handle t(H5Aget_type(a.get()), H5Tclose);
  if (H5Tget_class(t.get()) != H5T_STRING)
    fail(file, where, std::string("attribute ") + name + ": expected a string");
  Handle space(H5Aget_space(a.get()), H5Sclose);
  if (H5Sget_simple_extent_type(space.get()) != H5S_SCALAR)
    fail(file, where, std::string("attribute ") + name + ": expected a scalar string");
  if (H5Tis_variable_str(t.get()) > 0) {
    Handle mt(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(mt.get(), H5T_VARIABLE);
    char* p = nullptr;
    if (H5Aread(a.get(), mt.get(), &p) < 0 || !p)
      fail(file, where, std::string("cannot read attribute ") + name);
    std::string s(p);
    H5free_memory(p);
    return s;
  }
  const size_t n = H5Tget_size(t.get());
  if (n == 0 || n > (64u << 20)) fail(file, where, std::string("attribute ") + name + ": bad string size");
  std::string s(n, '\0');
  if (H5Aread(a.get(), t.get(), s.data()) < 0)
    fail(file, where, std::string("cannot read attribute ") + name);
  s.resize(std::strlen(s.c_str()));
  return s;
}

int64_t int_attr(const std::string& file, hid_t obj, const std::string& where, const char* name) {
  Handle a(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
  if (!a.ok()) fail(file, where, std::string("expected the attribute ") + name);
  Handle t(H5Aget_type(a.get()), H5Tclose);
  if (H5Tget_class(t.get()) != H5T_INTEGER)
    fail(file, where, std::string("attribute ") + name + ": expected an integer");
  Handle space(H5Aget_space(a.get()), H5Sclose);
  if (H5Sget_simple_extent_npoints(space.get()) != 1)
    fail(file, where, std::string("attribute ") + name + ": expected one integer");
  int64_t v = 0;
  if (H5Aread(a.get(), H5T_NATIVE_INT64, &v) < 0)
    fail(file, where, std::string("cannot read attribute ") + name);
  return v;
}

// One column label: a tuple of strings (a MultiIndex entry) or a single string.
std::vector<std::string> label_of(const std::string& file, const std::string& where,
                                  const detail::PyValue& v) {
  std::vector<std::string> out;
  if (v.kind == detail::PyValue::Kind::kStr) return {v.s};
  if (!v.is_sequence()) fail(file, where, "expected a column label (a string or a tuple of strings)");
  for (const auto& p : v.items) {
    if (p->kind == detail::PyValue::Kind::kStr)
      out.push_back(p->s);
    else if (p->kind == detail::PyValue::Kind::kInt)
      out.push_back(std::to_string(p->i));
    else
      fail(file, where, "expected a column label made of strings");
  }
  return out;
}

std::vector<std::vector<std::string>> labels_of(const std::string& file, const std::string& where,
                                                const detail::PyValue& list) {
  if (!list.is_sequence()) fail(file, where, "expected a list of column labels");
  std::vector<std::vector<std::string>> out;
  out.reserve(list.items.size());
  for (const auto& it : list.items) out.push_back(label_of(file, where, *it));
  return out;
}

// Level names of the columns from the group's pickled `info` (info[1]["names"]), when present.
std::vector<std::string> column_level_names(const std::string& file, hid_t group, const std::string& where) {
  if (!has_attr(group, "info")) return {};
  const auto info = detail::unpickle(string_attr(file, group, where, "info"), file + " " + where + "/info");
  if (info->kind != detail::PyValue::Kind::kDict) return {};
  for (size_t k = 0; k + 1 < info->items.size(); k += 2) {
    const auto& key = *info->items[k];
    if (key.kind != detail::PyValue::Kind::kInt || key.i != 1) continue;
    const auto& d = *info->items[k + 1];
    if (d.kind != detail::PyValue::Kind::kDict) return {};
    for (size_t j = 0; j + 1 < d.items.size(); j += 2) {
      if (d.items[j]->kind != detail::PyValue::Kind::kStr || d.items[j]->s != "names") continue;
      std::vector<std::string> names;
      const auto& n = *d.items[j + 1];
      if (!n.is_sequence()) return {};
      for (const auto& x : n.items) names.push_back(x->kind == detail::PyValue::Kind::kStr ? x->s : "");
      return names;
    }
  }
  return {};
}

// Over 80 lines: the pandas "table" layout in one pass (index column, column labels, value
// blocks), each part needing the names read before it.
detail::DlcTable read_table_layout(const H5File& h5, const std::string& key) {
  const std::string& file = h5.name();
  const std::string gpath = "/" + key, dpath = gpath + "/table";
  Handle g(H5Gopen2(h5.id(), gpath.c_str(), H5P_DEFAULT), H5Gclose);
  if (!g.ok()) fail(file, gpath, "cannot open the group");
  if (!h5.exists(dpath)) fail(file, dpath, "expected the pandas table dataset");
  Handle d(H5Dopen2(h5.id(), dpath.c_str(), H5P_DEFAULT), H5Dclose);
  if (!d.ok()) fail(file, dpath, "cannot open the dataset");
  Handle type(H5Dget_type(d.get()), H5Tclose);
  if (H5Tget_class(type.get()) != H5T_COMPOUND) fail(file, dpath, "expected a compound (table) dataset");
  Handle space(H5Dget_space(d.get()), H5Sclose);
  if (H5Sget_simple_extent_ndims(space.get()) != 1) fail(file, dpath, "expected a one-dimensional table");
  hsize_t rows = 0;
  H5Sget_simple_extent_dims(space.get(), &rows, nullptr);

  detail::DlcTable t;
  t.level_names = column_level_names(file, g.get(), gpath);
  const int members = H5Tget_nmembers(type.get());
  // Index column: integer frame numbers (predictions) or strings (image names).
  if (H5Tget_member_index(type.get(), "index") >= 0) {
    const int k = H5Tget_member_index(type.get(), "index");
    Handle mt(H5Tget_member_type(type.get(), static_cast<unsigned>(k)), H5Tclose);
    if (H5Tget_class(mt.get()) == H5T_INTEGER) {
      std::vector<int64_t> idx(rows);
      Handle rt(H5Tcreate(H5T_COMPOUND, sizeof(int64_t)), H5Tclose);
      H5Tinsert(rt.get(), "index", 0, H5T_NATIVE_INT64);
      if (rows > 0 && H5Dread(d.get(), rt.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, idx.data()) < 0)
        fail(file, dpath, "cannot read the index column");
      for (auto v : idx) t.frame_names.push_back(std::to_string(v));
    } else if (H5Tget_class(mt.get()) == H5T_STRING && H5Tis_variable_str(mt.get()) <= 0) {
      const size_t n = H5Tget_size(mt.get());
      std::vector<char> buf(rows * n);
      Handle st(H5Tcopy(mt.get()), H5Tclose);
      Handle rt(H5Tcreate(H5T_COMPOUND, n), H5Tclose);
      H5Tinsert(rt.get(), "index", 0, st.get());
      if (rows > 0 && H5Dread(d.get(), rt.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()) < 0)
        fail(file, dpath, "cannot read the index column");
      for (hsize_t r = 0; r < rows; ++r)
        t.frame_names.emplace_back(buf.data() + r * n, strnlen(buf.data() + r * n, n));
    }
  }
  // Column labels of the whole frame, then the blocks that hold them.
  const auto nia = detail::unpickle(string_attr(file, g.get(), gpath, "non_index_axes"),
                                    file + " " + gpath + "/non_index_axes");
  if (!nia->is_sequence() || nia->items.empty() || !nia->items[0]->is_sequence() ||
      nia->items[0]->items.size() != 2)
    fail(file, gpath + "/non_index_axes", "expected [(1, [column labels])]");
  t.columns = labels_of(file, gpath + "/non_index_axes", *nia->items[0]->items[1]);
  std::map<std::vector<std::string>, size_t> column_of;
  for (size_t c = 0; c < t.columns.size(); ++c) column_of.emplace(t.columns[c], c);
  t.values.assign(static_cast<size_t>(rows) * t.columns.size(), std::numeric_limits<double>::quiet_NaN());
  std::vector<bool> filled(t.columns.size(), false);
  for (int m = 0; m < members; ++m) {
    char* raw = H5Tget_member_name(type.get(), static_cast<unsigned>(m));
    const std::string name = raw ? raw : "";
    H5free_memory(raw);
    if (name.rfind("values_block_", 0) != 0) continue;
    const std::string where = dpath + " field " + name;
    const std::string kind_attr = name + "_kind";
    if (!has_attr(d.get(), kind_attr.c_str())) fail(file, where, "expected the attribute " + kind_attr);
    const auto kind =
        detail::unpickle(string_attr(file, d.get(), where, kind_attr.c_str()), file + " " + kind_attr);
    const auto cols = labels_of(file, where, *kind);
    Handle mt(H5Tget_member_type(type.get(), static_cast<unsigned>(m)), H5Tclose);
    size_t width = 1;
    if (H5Tget_class(mt.get()) == H5T_ARRAY) {
      if (H5Tget_array_ndims(mt.get()) != 1) fail(file, where, "expected a one-dimensional array field");
      hsize_t dim = 0;
      H5Tget_array_dims2(mt.get(), &dim);
      width = static_cast<size_t>(dim);
      Handle base(H5Tget_super(mt.get()), H5Tclose);
      if (H5Tget_class(base.get()) != H5T_FLOAT && H5Tget_class(base.get()) != H5T_INTEGER)
        fail(file, where, "expected numbers");
    } else if (H5Tget_class(mt.get()) != H5T_FLOAT && H5Tget_class(mt.get()) != H5T_INTEGER) {
      fail(file, where, "expected numbers");
    }
    if (width != cols.size())
      fail(file, where,
           "holds " + std::to_string(width) + " values per row but " + kind_attr + " names " +
               std::to_string(cols.size()) + " columns");
    if (width == 0) continue;
    const hsize_t dims[1] = {width};
    Handle at(H5Tarray_create2(H5T_NATIVE_DOUBLE, 1, dims), H5Tclose);
    Handle rt(H5Tcreate(H5T_COMPOUND, width * sizeof(double)), H5Tclose);
    H5Tinsert(rt.get(), name.c_str(), 0, at.get());
    std::vector<double> block(static_cast<size_t>(rows) * width);
    if (rows > 0 && H5Dread(d.get(), rt.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, block.data()) < 0)
      fail(file, where, "cannot read the values");
    for (size_t c = 0; c < width; ++c) {
      auto it = column_of.find(cols[c]);
      if (it == column_of.end()) fail(file, where, "column " + cols[c].back() + " is not in non_index_axes");
      filled[it->second] = true;
      for (hsize_t r = 0; r < rows; ++r) t.values[r * t.columns.size() + it->second] = block[r * width + c];
    }
  }
  for (size_t c = 0; c < filled.size(); ++c)
    if (!filled[c])
      fail(file, dpath,
           "no values block holds column " + (t.columns[c].empty() ? std::string() : t.columns[c].back()));
  t.rows = static_cast<int64_t>(rows);
  return t;
}

// A 1-D dataset of strings (fixed or variable length).
std::vector<std::string> read_strings(const std::string& file, hid_t loc, const std::string& path) {
  Handle d(H5Dopen2(loc, path.c_str(), H5P_DEFAULT), H5Dclose);
  if (!d.ok()) fail(file, path, "expected a dataset");
  Handle t(H5Dget_type(d.get()), H5Tclose);
  Handle space(H5Dget_space(d.get()), H5Sclose);
  const hssize_t n = H5Sget_simple_extent_npoints(space.get());
  if (n < 0 || n > (1 << 26)) fail(file, path, "bad size");
  std::vector<std::string> out;
  if (H5Tget_class(t.get()) != H5T_STRING) fail(file, path, "expected strings");
  if (H5Tis_variable_str(t.get()) > 0) {
    std::vector<char*> p(static_cast<size_t>(n), nullptr);
    Handle mt(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(mt.get(), H5T_VARIABLE);
    if (n > 0 && H5Dread(d.get(), mt.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, p.data()) < 0)
      fail(file, path, "cannot read");
    for (auto* s : p) out.emplace_back(s ? s : ""), H5free_memory(s);
    return out;
  }
  const size_t w = H5Tget_size(t.get());
  std::vector<char> buf(static_cast<size_t>(n) * w);
  if (n > 0 && H5Dread(d.get(), t.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()) < 0)
    fail(file, path, "cannot read");
  for (hssize_t i = 0; i < n; ++i) out.emplace_back(buf.data() + i * w, strnlen(buf.data() + i * w, w));
  return out;
}

std::vector<int64_t> read_ints(const std::string& file, hid_t loc, const std::string& path) {
  Handle d(H5Dopen2(loc, path.c_str(), H5P_DEFAULT), H5Dclose);
  if (!d.ok()) fail(file, path, "expected a dataset");
  Handle t(H5Dget_type(d.get()), H5Tclose);
  if (H5Tget_class(t.get()) != H5T_INTEGER) fail(file, path, "expected integers");
  Handle space(H5Dget_space(d.get()), H5Sclose);
  const hssize_t n = H5Sget_simple_extent_npoints(space.get());
  if (n < 0 || n > (1 << 28)) fail(file, path, "bad size");
  std::vector<int64_t> v(static_cast<size_t>(n));
  if (n > 0 && H5Dread(d.get(), H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
    fail(file, path, "cannot read");
  return v;
}

// Labels of a (Multi)Index stored as `<prefix>_levelL` / `<prefix>_labelL` (or one `<prefix>`).
std::vector<std::vector<std::string>> read_index(const H5File& h5, hid_t g, const std::string& gpath,
                                                 const std::string& prefix) {
  const std::string& file = h5.name();
  std::vector<std::vector<std::string>> out;
  const std::string nlevels_attr = prefix + "_nlevels";
  if (!has_attr(g, nlevels_attr.c_str())) {
    const std::string path = gpath + "/" + prefix;
    Handle d(H5Dopen2(g, prefix.c_str(), H5P_DEFAULT), H5Dclose);
    if (!d.ok()) fail(file, path, "expected a dataset");
    Handle t(H5Dget_type(d.get()), H5Tclose);
    if (H5Tget_class(t.get()) == H5T_INTEGER) {
      for (auto v : read_ints(file, g, prefix)) out.push_back({std::to_string(v)});
    } else {
      for (auto& s : read_strings(file, g, prefix)) out.push_back({std::move(s)});
    }
    return out;
  }
  const int64_t levels = int_attr(file, g, gpath, nlevels_attr.c_str());
  if (levels < 1 || levels > 16) fail(file, gpath, nlevels_attr + ": expected 1 to 16 levels");
  for (int64_t l = 0; l < levels; ++l) {
    const std::string lv = prefix + "_level" + std::to_string(l), lb = prefix + "_label" + std::to_string(l);
    Handle d(H5Dopen2(g, lv.c_str(), H5P_DEFAULT), H5Dclose);
    if (!d.ok()) fail(file, gpath + "/" + lv, "expected a dataset");
    Handle t(H5Dget_type(d.get()), H5Tclose);
    std::vector<std::string> names;
    if (H5Tget_class(t.get()) == H5T_INTEGER)
      for (auto v : read_ints(file, g, lv)) names.push_back(std::to_string(v));
    else
      names = read_strings(file, g, lv);
    const auto codes = read_ints(file, g, lb);
    if (l == 0) out.resize(codes.size());
    if (codes.size() != out.size()) fail(file, gpath + "/" + lb, "levels of different lengths");
    for (size_t i = 0; i < codes.size(); ++i) {
      const int64_t c = codes[i];
      if (c < -1 || c >= static_cast<int64_t>(names.size()))
        fail(file, gpath + "/" + lb,
             "code " + std::to_string(c) + " outside the " + std::to_string(names.size()) + " level values");
      out[i].push_back(c < 0 ? std::string() : names[static_cast<size_t>(c)]);
    }
  }
  return out;
}

detail::DlcTable read_fixed_layout(const H5File& h5, const std::string& key) {
  const std::string& file = h5.name();
  const std::string gpath = "/" + key;
  Handle g(H5Gopen2(h5.id(), gpath.c_str(), H5P_DEFAULT), H5Gclose);
  if (!g.ok()) fail(file, gpath, "cannot open the group");
  const int64_t nblocks = has_attr(g.get(), "nblocks") ? int_attr(file, g.get(), gpath, "nblocks") : 1;
  if (nblocks < 1 || nblocks > 64) fail(file, gpath, "nblocks: expected 1 to 64");
  detail::DlcTable t;
  const auto rows_index = read_index(h5, g.get(), gpath, "axis1");
  for (const auto& r : rows_index) {
    std::string name;
    for (const auto& s : r) {
      if (s.empty()) continue;
      if (!name.empty()) name.push_back('/');
      name += s;
    }
    t.frame_names.push_back(name);
  }
  const size_t rows = rows_index.size();
  t.columns = read_index(h5, g.get(), gpath, "axis0");
  std::map<std::vector<std::string>, size_t> column_of;
  for (size_t c = 0; c < t.columns.size(); ++c) column_of.emplace(t.columns[c], c);
  t.values.assign(rows * t.columns.size(), std::numeric_limits<double>::quiet_NaN());
  for (int64_t b = 0; b < nblocks; ++b) {
    const std::string bp = "block" + std::to_string(b);
    const auto items = read_index(h5, g.get(), gpath, bp + "_items");
    const std::string vpath = bp + "_values";
    Handle d(H5Dopen2(g.get(), vpath.c_str(), H5P_DEFAULT), H5Dclose);
    if (!d.ok()) fail(file, gpath + "/" + vpath, "expected a dataset");
    Handle space(H5Dget_space(d.get()), H5Sclose);
    hsize_t dims[2] = {0, 0};
    if (H5Sget_simple_extent_ndims(space.get()) != 2)
      fail(file, gpath + "/" + vpath, "expected a two-dimensional block");
    H5Sget_simple_extent_dims(space.get(), dims, nullptr);
    // pandas stores a DataFrame block as rows x items; accept the transpose too.
    const bool by_rows = dims[0] == rows && dims[1] == items.size();
    if (!by_rows && !(dims[1] == rows && dims[0] == items.size()))
      fail(file, gpath + "/" + vpath,
           "shape " + std::to_string(dims[0]) + " x " + std::to_string(dims[1]) + " does not match " +
               std::to_string(rows) + " rows x " + std::to_string(items.size()) + " columns");
    std::vector<double> v(static_cast<size_t>(dims[0] * dims[1]));
    if (!v.empty() && H5Dread(d.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
      fail(file, gpath + "/" + vpath, "cannot read the values (numbers expected)");
    for (size_t c = 0; c < items.size(); ++c) {
      auto it = column_of.find(items[c]);
      if (it == column_of.end())
        fail(file, gpath + "/" + bp + "_items", "a block column is not among the frame's columns");
      for (size_t r = 0; r < rows; ++r)
        t.values[r * t.columns.size() + it->second] = by_rows ? v[r * items.size() + c] : v[c * rows + r];
    }
  }
  t.rows = static_cast<int64_t>(rows);
  t.level_names.clear();
  return t;
}

}  // namespace

Track2D read_dlc_h5(const std::filesystem::path& path, const Read2DOptions& options, Warnings* warnings) {
  const std::string file = path.string();
  H5File h5(file);
  // The DataFrame's key: DeepLabCut's own names first, else the only top-level group.
  std::string key;
  for (const char* k : {"df_with_missing", "keypoints"})
    if (h5.exists(std::string("/") + k)) {
      key = k;
      break;
    }
  if (key.empty()) {
    H5G_info_t info{};
    if (H5Gget_info(h5.id(), &info) < 0 || info.nlinks != 1)
      fail(file, "/", "expected a DeepLabCut DataFrame under /df_with_missing (or a single top-level key)");
    char name[256] = {};
    H5Lget_name_by_idx(h5.id(), ".", H5_INDEX_NAME, H5_ITER_INC, 0, name, sizeof name, H5P_DEFAULT);
    key = name;
  }
  Handle g(H5Gopen2(h5.id(), ("/" + key).c_str(), H5P_DEFAULT), H5Gclose);
  if (!g.ok()) fail(file, "/" + key, "expected a group (a pandas DataFrame)");
  const std::string type =
      has_attr(g.get(), "pandas_type") ? string_attr(file, g.get(), "/" + key, "pandas_type") : "";
  detail::DlcTable t;
  if (type == "frame_table")
    t = read_table_layout(h5, key);
  else if (type == "frame")
    t = read_fixed_layout(h5, key);
  else
    fail(file, "/" + key,
         "expected a pandas DataFrame (pandas_type frame_table or frame), found " +
             (type.empty() ? "none" : "'" + type + "'"));
  Track2D track = detail::dlc_columns_to_track(file, "/" + key, t, options, warnings);
  if (track.meta.name.empty()) track.meta.name = path.stem().string();
  track.meta.source = file;
  return track;
}

}  // namespace quadmotion::io

namespace quadmotion::io::detail {

namespace {
// The HDF5 signature; it wins over a shared extension (an .h5 saved as .csv).
bool sniff_hdf5(std::string_view head) { return head.rfind("\x89HDF\r\n\x1a\n", 0) == 0; }
}  // namespace

const FormatSpec& dlc_h5_format() {
  static const FormatSpec spec{
      .format = Format::kDlcH5,
      .name = "dlc-h5",
      .title = "DeepLabCut .h5",
      .extensions = {".h5", ".hdf5", ".hdf"},
      .extension_decides = true,
      .sniff_scope = SniffScope::kOverExtension,
      .sniff = sniff_hdf5,
      .binary = true,
      .two_d = true,
      .holds = kHoldsIndividuals,
      .read_track = read_dlc_h5,
      .read_only_reason =
          "DeepLabCut .h5 is read only; write the DeepLabCut CSV (dlc), which DeepLabCut reads too",
  };
  return spec;
}

}  // namespace quadmotion::io::detail
