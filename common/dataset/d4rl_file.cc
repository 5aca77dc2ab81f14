#include "common/dataset/d4rl_file.h"

#include <hdf5.h>

#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <utility>

#include "common/binary_io.h"

namespace es::dataset {
namespace {

// An HDF5 handle closed by its own close function when it goes out of scope.
class Handle {
 public:
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  Handle(Handle&& other) noexcept : id_(std::exchange(other.id_, -1)), close_(other.close_) {}
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }
  // Closes it now; false when the close failed (for a file: what it still had to write could not be written).
  bool close() { return close_(std::exchange(id_, -1)) >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

// HDF5 prints a stack of errors to stderr by default; es-rl reports its own one line instead. Nor does its atexit
// handler run: HDF5 1.10's crashes on a file whose close failed (a full disk), and every file here is closed by
// the code that opened it. Both before anything else of HDF5 runs.
void silence_hdf5() {
  static const bool silenced = [] {
    H5dont_atexit();
    return H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr) >= 0;
  }();
  (void)silenced;
}

class Reader {
 public:
  explicit Reader(std::string path)
      : path_(std::move(path)), file_(H5Fopen(path_.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose) {
    if (!file_.ok()) {
      const bool exists = std::filesystem::exists(path_);
      fail(exists ? "is not an HDF5 file (or is damaged)" : "does not exist");
    }
  }

  // Also false for a key under a group the file lacks (H5Lexists fails on a missing intermediate group).
  bool has(const char* key) const {
    const std::string path(key);
    for (size_t slash = path.find('/'); slash != std::string::npos; slash = path.find('/', slash + 1))
      if (H5Lexists(file_.get(), path.substr(0, slash).c_str(), H5P_DEFAULT) <= 0) return false;
    return H5Lexists(file_.get(), key, H5P_DEFAULT) > 0;
  }

  // A float array of `rows` x `width` (width 0: one value per row, stored (N,) or (N, 1)), as a width x rows
  // matrix; rows < 0 takes the row count from the file.
  Matrix floats(const char* key, int64_t rows, int width) const {
    Handle set = open(key);
    const auto dims = shape(set, key, width);
    check_rows(key, dims.first, rows);
    const H5T_class_t cls = H5Tget_class(Handle(H5Dget_type(set.get()), H5Tclose).get());
    if (cls != H5T_FLOAT && cls != H5T_INTEGER) fail(std::string("key '") + key + "' is not numeric");
    Matrix m(dims.second, dims.first);
    if (m.size() > 0 && H5Dread(set.get(), H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, m.data()) < 0)
      fail(std::string("cannot read key '") + key + "'");
    for (Eigen::Index j = 0; j < m.cols(); ++j)
      for (Eigen::Index i = 0; i < m.rows(); ++i)
        if (!std::isfinite(m(i, j)))
          fail(std::string("key '") + key + "' row " + std::to_string(j) + " holds a non-finite value (" +
               std::to_string(m(i, j)) + ")");
    return m;
  }

  // A flag per row, stored as bool (an HDF5 enum of one byte, as h5py writes numpy bools) or as integers 0/1.
  std::vector<uint8_t> flags(const char* key, int64_t rows) const {
    Handle set = open(key);
    const auto dims = shape(set, key, 0);
    check_rows(key, dims.first, rows);
    Handle type(H5Dget_type(set.get()), H5Tclose);
    const H5T_class_t cls = H5Tget_class(type.get());
    std::vector<int64_t> values(static_cast<size_t>(dims.first));
    if (cls == H5T_ENUM) {
      // An enum converts only to an enum, so read its one-byte values raw through its native twin.
      Handle native(H5Tget_native_type(type.get(), H5T_DIR_ASCEND), H5Tclose);
      if (H5Tget_size(native.get()) != 1) fail(std::string("key '") + key + "' is an enum wider than a bool");
      std::vector<int8_t> raw(values.size());
      if (!raw.empty() && H5Dread(set.get(), native.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, raw.data()) < 0)
        fail(std::string("cannot read key '") + key + "'");
      for (size_t i = 0; i < raw.size(); ++i) values[i] = raw[i];
    } else if (cls == H5T_INTEGER) {
      if (!values.empty() && H5Dread(set.get(), H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) < 0)
        fail(std::string("cannot read key '") + key + "'");
    } else {
      fail(std::string("key '") + key + "' is neither bool nor integer");
    }
    std::vector<uint8_t> out(values.size());
    for (size_t i = 0; i < values.size(); ++i) {
      if (values[i] != 0 && values[i] != 1)
        fail(std::string("key '") + key + "' row " + std::to_string(i) + " is " + std::to_string(values[i]) +
             ", not a flag (0 or 1)");
      out[i] = static_cast<uint8_t>(values[i]);
    }
    return out;
  }

  // A scalar string, fixed-length (as es-collect writes it) or variable-length (as h5py writes a Python str).
  std::string text(const char* key) const {
    Handle set = open(key);
    Handle type(H5Dget_type(set.get()), H5Tclose);
    if (H5Tget_class(type.get()) != H5T_STRING) fail(std::string("key '") + key + "' is not a string");
    Handle space(H5Dget_space(set.get()), H5Sclose);
    if (H5Sget_simple_extent_npoints(space.get()) != 1) fail(std::string("key '") + key + "' is not one string");
    if (H5Tis_variable_str(type.get()) > 0) {
      char* value = nullptr;
      if (H5Dread(set.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &value) < 0 || value == nullptr)
        fail(std::string("cannot read key '") + key + "'");
      std::string out(value);
      H5free_memory(value);
      return out;
    }
    const size_t size = H5Tget_size(type.get());
    if (size > 4096) fail(std::string("key '") + key + "' is a string of " + std::to_string(size) + " bytes");
    std::string out(size, '\0');
    if (H5Dread(set.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
      fail(std::string("cannot read key '") + key + "'");
    out.resize(out.find('\0') == std::string::npos ? out.size() : out.find('\0'));
    return out;
  }

  [[noreturn]] void fail(const std::string& what) const { throw std::runtime_error("dataset " + path_ + ": " + what); }

 private:
  Handle open(const char* key) const {
    if (!has(key)) fail(std::string("has no key '") + key + "'");
    Handle set(H5Dopen2(file_.get(), key, H5P_DEFAULT), H5Dclose);
    if (!set.ok()) fail(std::string("key '") + key + "' is not a dataset");
    return set;
  }

  // (rows, width) of a (N, width) array, or of a per-row array (N,) or (N, 1) when width is 0.
  std::pair<int64_t, int> shape(const Handle& set, const char* key, int width) const {
    Handle space(H5Dget_space(set.get()), H5Sclose);
    const int rank = H5Sget_simple_extent_ndims(space.get());
    hsize_t dims[2] = {0, 0};
    if (rank < 1 || rank > 2 || H5Sget_simple_extent_dims(space.get(), dims, nullptr) < 0)
      fail(std::string("key '") + key + "' has rank " + std::to_string(rank) + ", expected 1 or 2");
    const auto rows = static_cast<int64_t>(dims[0]);
    if (width == 0) {
      if (rank == 2 && dims[1] != 1)
        fail(std::string("key '") + key + "' has shape (" + std::to_string(dims[0]) + ", " +
             std::to_string(dims[1]) + "), expected one value per row");
      return {rows, 1};
    }
    if (rank != 2) fail(std::string("key '") + key + "' has rank 1, expected (rows, " + std::to_string(width) + ")");
    if (width > 0 && static_cast<int64_t>(dims[1]) != width)
      fail(std::string("key '") + key + "' has " + std::to_string(dims[1]) + " columns, the env needs " +
           std::to_string(width));
    return {rows, static_cast<int>(dims[1])};
  }

  void check_rows(const char* key, int64_t got, int64_t want) const {
    if (want >= 0 && got != want)
      fail(std::string("key '") + key + "' has " + std::to_string(got) + " rows, 'observations' has " +
           std::to_string(want));
  }

  std::string path_;
  Handle file_;
};

void write_array(hid_t file, const char* key, hid_t file_type, hid_t mem_type, const void* data, int rank,
                 const hsize_t* dims, const std::string& path) {
  Handle space(H5Screate_simple(rank, dims, nullptr), H5Sclose);
  Handle set(H5Dcreate2(file, key, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
  if (!space.ok() || !set.ok() || H5Dwrite(set.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    throw std::runtime_error("dataset " + path + ": cannot write key '" + key + "'");
}

}  // namespace

D4rlData read_d4rl(const std::string& path, int obs_dim, int act_dim) {
  silence_hdf5();
  const Reader file(path);
  D4rlData d;
  // -1: any width, checked against the env's when given.
  d.observations = file.floats("observations", -1, obs_dim > 0 ? obs_dim : -1);
  const int64_t n = d.observations.cols();
  if (n == 0) file.fail("key 'observations' has no rows");
  d.actions = file.floats("actions", n, act_dim > 0 ? act_dim : -1);
  d.rewards = file.floats("rewards", n, 0);
  d.terminals = file.flags("terminals", n);
  if (file.has("timeouts")) d.timeouts = file.flags("timeouts", n);
  if (file.has("next_observations")) d.next_observations = file.floats("next_observations", n, d.obs_dim());
  if (file.has("metadata/env_id")) d.env_id = file.text("metadata/env_id");
  return d;
}

void write_d4rl(const std::string& path, const D4rlData& d) {
  const auto n = static_cast<size_t>(d.rows());
  const bool sizes_agree = d.observations.cols() == d.rows() && d.actions.cols() == d.rows() &&
                           d.terminals.size() == n && (d.timeouts.empty() || d.timeouts.size() == n) &&
                           (d.next_observations.size() == 0 || d.next_observations.cols() == d.rows());
  if (!sizes_agree) throw std::invalid_argument("dataset " + path + ": arrays of different row counts");
  silence_hdf5();
  // Written beside the target and put in its place, so a reader never sees half a file.
  write_beside(path, [&](const std::string& tmp) {
    Handle file(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
    if (!file.ok()) throw std::runtime_error("dataset " + path + ": cannot create " + tmp);
    {  // every object of the file closed before it, so that its own close is the last write
      const auto table = [&](const char* key, const Matrix& m) {
        const hsize_t dims[2] = {n, static_cast<hsize_t>(m.rows())};
        write_array(file.get(), key, H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, m.data(), 2, dims, path);
      };
      table("observations", d.observations);
      table("actions", d.actions);
      if (d.next_observations.size() > 0) table("next_observations", d.next_observations);
      const hsize_t dims[1] = {n};
      write_array(file.get(), "rewards", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, d.rewards.data(), 1, dims, path);
      // numpy's bool as h5py stores it: an int8 enum {FALSE = 0, TRUE = 1}.
      Handle boolean(H5Tenum_create(H5T_NATIVE_INT8), H5Tclose);
      const int8_t no = 0, yes = 1;
      H5Tenum_insert(boolean.get(), "FALSE", &no);
      H5Tenum_insert(boolean.get(), "TRUE", &yes);
      write_array(file.get(), "terminals", boolean.get(), boolean.get(), d.terminals.data(), 1, dims, path);
      if (!d.timeouts.empty())
        write_array(file.get(), "timeouts", boolean.get(), boolean.get(), d.timeouts.data(), 1, dims, path);
      if (!d.env_id.empty()) {
        Handle group(H5Gcreate2(file.get(), "metadata", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
        Handle text(H5Tcopy(H5T_C_S1), H5Tclose);
        H5Tset_size(text.get(), d.env_id.size());
        Handle scalar(H5Screate(H5S_SCALAR), H5Sclose);
        Handle set(H5Dcreate2(group.get(), "env_id", text.get(), scalar.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                   H5Dclose);
        if (!group.ok() || !set.ok() ||
            H5Dwrite(set.get(), text.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, d.env_id.data()) < 0)
          throw std::runtime_error("dataset " + path + ": cannot write key 'metadata/env_id'");
      }
    }
    if (H5Fflush(file.get(), H5F_SCOPE_GLOBAL) < 0 || !file.close())
      throw std::runtime_error("dataset " + path + ": cannot write " + tmp + " to its end (disk full?)");
  });
}

}  // namespace es::dataset
