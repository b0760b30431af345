#include "common/h5file.h"

#include <hdf5.h>

#include <numeric>
#include <utility>

namespace demfem::h5 {
namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw Error(path + ": " + what);
}

struct Silence {
  // HDF5 prints its own error stack to stderr by default; we report errors ourselves.
  Silence() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }
};
const Silence silence_once;

template <typename T>
hid_t native_type();
template <>
hid_t native_type<double>() {
  return H5T_NATIVE_DOUBLE;
}
template <>
hid_t native_type<std::int32_t>() {
  return H5T_NATIVE_INT32;
}
template <>
hid_t native_type<std::int64_t>() {
  return H5T_NATIVE_INT64;
}

// The rows [first, first + count) that `rank` of `size` writes of a dataset of `rows` rows.
std::pair<hsize_t, hsize_t> row_block(hsize_t rows, int rank, int size) {
  const hsize_t first = rows * hsize_t(rank) / hsize_t(size);
  const hsize_t end = rows * hsize_t(rank + 1) / hsize_t(size);
  return {first, end - first};
}

template <typename T>
void write_dataset(hid_t file, const std::string& path, const std::string& name,
                   const std::vector<T>& data, const std::vector<std::uint64_t>& shape,
                   const Parallel* parallel) {
  const std::uint64_t count =
      std::accumulate(shape.begin(), shape.end(), std::uint64_t{1}, std::multiplies<>());
  if (count != data.size()) fail(path, name + ": data size does not match its shape");
  std::vector<hsize_t> dims(shape.begin(), shape.end());
  hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
  if (H5Lexists(file, name.c_str(), H5P_DEFAULT) > 0) H5Ldelete(file, name.c_str(), H5P_DEFAULT);
  hid_t set = H5Dcreate2(file, name.c_str(), native_type<T>(), space, H5P_DEFAULT, H5P_DEFAULT,
                         H5P_DEFAULT);
  if (set < 0) {
    H5Sclose(space);
    fail(path, "cannot create dataset " + name);
  }
  herr_t status = 0;
  if (!parallel) {
    if (!data.empty())
      status = H5Dwrite(set, native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data());
  } else {
    // This rank's block of rows, in one collective write (a rank with no rows still takes part).
    const hsize_t rows = dims.empty() ? 1 : dims[0];
    const hsize_t row_size = rows > 0 ? hsize_t(count) / rows : 0;
    const auto [first, block] = row_block(rows, parallel->rank, parallel->size);
    std::vector<hsize_t> start(dims.size(), 0), extent = dims;
    if (!dims.empty()) {
      start[0] = first;
      extent[0] = block;
    }
    hid_t file_space = H5Dget_space(set);
    if (!dims.empty())
      H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start.data(), nullptr, extent.data(),
                          nullptr);
    const hsize_t local = block * row_size;
    hid_t memory_space = H5Screate_simple(1, &local, nullptr);
    if (local == 0) {
      H5Sselect_none(file_space);
      H5Sselect_none(memory_space);
    }
    hid_t transfer = H5Pcreate(H5P_DATASET_XFER);
    H5Pset_dxpl_mpio(transfer, H5FD_MPIO_COLLECTIVE);
    const T* from = data.empty() ? nullptr : data.data() + first * row_size;
    status = H5Dwrite(set, native_type<T>(), memory_space, file_space, transfer, from);
    H5Pclose(transfer);
    H5Sclose(memory_space);
    H5Sclose(file_space);
  }
  H5Dclose(set);
  H5Sclose(space);
  if (status < 0) fail(path, "cannot write dataset " + name);
}

template <typename T>
std::vector<T> read_dataset(hid_t file, const std::string& path, const std::string& name) {
  if (H5Lexists(file, name.c_str(), H5P_DEFAULT) <= 0) fail(path, "missing dataset " + name);
  hid_t set = H5Dopen2(file, name.c_str(), H5P_DEFAULT);
  if (set < 0) fail(path, "cannot open dataset " + name);
  hid_t space = H5Dget_space(set);
  const hssize_t count = H5Sget_simple_extent_npoints(space);
  H5Sclose(space);
  if (count < 0) {
    H5Dclose(set);
    fail(path, "unreadable dataspace of " + name);
  }
  std::vector<T> data(static_cast<std::size_t>(count));
  herr_t status =
      count == 0 ? 0 : H5Dread(set, native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data());
  H5Dclose(set);
  if (status < 0) fail(path, "cannot read dataset " + name + " (corrupt or wrong type)");
  return data;
}

}  // namespace

File::File(const std::string& path, Mode mode) : path_(path) {
  switch (mode) {
    case Mode::read:
      if (H5Fis_hdf5(path.c_str()) <= 0) fail(path, "not a readable HDF5 file");
      id_ = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
      break;
    case Mode::read_write:
      id_ = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
      break;
    case Mode::create_truncate:
      id_ = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
      break;
  }
  if (id_ < 0) fail(path, "cannot open HDF5 file");
}

File::File(const std::string& path, const Parallel& parallel)
    : path_(path), parallel_(true), comm_(parallel) {
  hid_t access = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_fapl_mpio(access, parallel.comm, MPI_INFO_NULL);
  id_ = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access);
  H5Pclose(access);
  if (id_ < 0) fail(path, "cannot create HDF5 file through MPI-IO");
}

File::~File() {
  if (id_ >= 0) H5Fclose(id_);
}

void File::ensure_parent_groups(const std::string& name) {
  for (std::size_t pos = name.find('/', 1); pos != std::string::npos;
       pos = name.find('/', pos + 1)) {
    const std::string group = name.substr(0, pos);
    if (H5Lexists(id_, group.c_str(), H5P_DEFAULT) > 0) continue;
    hid_t g = H5Gcreate2(id_, group.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (g < 0) fail(path_, "cannot create group " + group);
    H5Gclose(g);
  }
}

void File::write(const std::string& name, const std::vector<double>& data,
                 const std::vector<std::uint64_t>& shape) {
  ensure_parent_groups(name);
  write_dataset(id_, path_, name, data, shape, parallel_ ? &comm_ : nullptr);
}
void File::write(const std::string& name, const std::vector<std::int32_t>& data,
                 const std::vector<std::uint64_t>& shape) {
  ensure_parent_groups(name);
  write_dataset(id_, path_, name, data, shape, parallel_ ? &comm_ : nullptr);
}
void File::write(const std::string& name, const std::vector<std::int64_t>& data,
                 const std::vector<std::uint64_t>& shape) {
  ensure_parent_groups(name);
  write_dataset(id_, path_, name, data, shape, parallel_ ? &comm_ : nullptr);
}

void File::write_attribute(const std::string& object, const std::string& name,
                           const std::vector<double>& values) {
  if (object != "/") ensure_parent_groups(object + "/x");
  hsize_t n = values.size();
  hid_t space = H5Screate_simple(1, &n, nullptr);
  if (H5Aexists_by_name(id_, object.c_str(), name.c_str(), H5P_DEFAULT) > 0)
    H5Adelete_by_name(id_, object.c_str(), name.c_str(), H5P_DEFAULT);
  hid_t attr = H5Acreate_by_name(id_, object.c_str(), name.c_str(), H5T_NATIVE_DOUBLE, space,
                                 H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  herr_t status = attr < 0 ? -1 : H5Awrite(attr, H5T_NATIVE_DOUBLE, values.data());
  if (attr >= 0) H5Aclose(attr);
  H5Sclose(space);
  if (status < 0) fail(path_, "cannot write attribute " + object + ":" + name);
}

void File::write_attribute(const std::string& object, const std::string& name,
                           const std::string& value) {
  if (object != "/") ensure_parent_groups(object + "/x");
  hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, value.empty() ? 1 : value.size());
  hid_t space = H5Screate(H5S_SCALAR);
  if (H5Aexists_by_name(id_, object.c_str(), name.c_str(), H5P_DEFAULT) > 0)
    H5Adelete_by_name(id_, object.c_str(), name.c_str(), H5P_DEFAULT);
  hid_t attr = H5Acreate_by_name(id_, object.c_str(), name.c_str(), type, space, H5P_DEFAULT,
                                 H5P_DEFAULT, H5P_DEFAULT);
  const char* text = value.empty() ? "" : value.c_str();
  herr_t status = attr < 0 ? -1 : H5Awrite(attr, type, text);
  if (attr >= 0) H5Aclose(attr);
  H5Sclose(space);
  H5Tclose(type);
  if (status < 0) fail(path_, "cannot write attribute " + object + ":" + name);
}

bool File::exists(const std::string& name) const {
  // Check each prefix: H5Lexists fails on a path whose parent is missing.
  for (std::size_t pos = name.find('/', 1);; pos = name.find('/', pos + 1)) {
    const std::string prefix = pos == std::string::npos ? name : name.substr(0, pos);
    if (H5Lexists(id_, prefix.c_str(), H5P_DEFAULT) <= 0) return false;
    if (pos == std::string::npos) return true;
  }
}

std::vector<std::uint64_t> File::shape(const std::string& name) const {
  if (!exists(name)) fail(path_, "missing dataset " + name);
  hid_t set = H5Dopen2(id_, name.c_str(), H5P_DEFAULT);
  if (set < 0) fail(path_, "cannot open dataset " + name);
  hid_t space = H5Dget_space(set);
  const int rank = H5Sget_simple_extent_ndims(space);
  std::vector<hsize_t> dims(rank > 0 ? rank : 0);
  if (rank > 0) H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  H5Sclose(space);
  H5Dclose(set);
  if (rank < 0) fail(path_, "unreadable dataspace of " + name);
  return {dims.begin(), dims.end()};
}

std::vector<double> File::read_doubles(const std::string& name) const {
  return read_dataset<double>(id_, path_, name);
}
std::vector<std::int64_t> File::read_integers(const std::string& name) const {
  return read_dataset<std::int64_t>(id_, path_, name);
}

bool File::has_attribute(const std::string& object, const std::string& name) const {
  return H5Aexists_by_name(id_, object.c_str(), name.c_str(), H5P_DEFAULT) > 0;
}

std::vector<double> File::read_attribute_doubles(const std::string& object,
                                                 const std::string& name) const {
  if (!has_attribute(object, name)) fail(path_, "missing attribute " + object + ":" + name);
  hid_t attr = H5Aopen_by_name(id_, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
  hid_t space = H5Aget_space(attr);
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  H5Sclose(space);
  std::vector<double> values(n > 0 ? n : 0);
  herr_t status = n > 0 ? H5Aread(attr, H5T_NATIVE_DOUBLE, values.data()) : 0;
  H5Aclose(attr);
  if (status < 0) fail(path_, "cannot read attribute " + object + ":" + name);
  return values;
}

std::string File::read_attribute_string(const std::string& object, const std::string& name) const {
  if (!has_attribute(object, name)) fail(path_, "missing attribute " + object + ":" + name);
  hid_t attr = H5Aopen_by_name(id_, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
  hid_t type = H5Aget_type(attr);
  std::string value;
  herr_t status = -1;
  if (H5Tget_class(type) != H5T_STRING) {
    status = -1;
  } else if (H5Tis_variable_str(type) > 0) {
    // Variable-length strings: what h5py writes for a Python str.
    hid_t mem = H5Tcopy(H5T_C_S1);
    H5Tset_size(mem, H5T_VARIABLE);
    H5Tset_cset(mem, H5Tget_cset(type));  // h5py writes UTF-8
    char* text = nullptr;
    status = H5Aread(attr, mem, &text);
    if (status >= 0 && text) {
      value = text;
      hid_t space = H5Aget_space(attr);
      H5Dvlen_reclaim(mem, space, H5P_DEFAULT, &text);
      H5Sclose(space);
    }
    H5Tclose(mem);
  } else {
    const std::size_t size = H5Tget_size(type);
    value.assign(size, '\0');
    hid_t mem = H5Tcopy(H5T_C_S1);
    H5Tset_size(mem, size);
    H5Tset_cset(mem, H5Tget_cset(type));
    status = H5Aread(attr, mem, value.data());
    H5Tclose(mem);
  }
  H5Tclose(type);
  H5Aclose(attr);
  if (status < 0) fail(path_, "cannot read attribute " + object + ":" + name + " as a string");
  while (!value.empty() && value.back() == '\0') value.pop_back();
  return value;
}

}  // namespace demfem::h5
