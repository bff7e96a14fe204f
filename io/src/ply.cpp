#include "jointscan/io/ply.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <set>
#include <sstream>
#include <string_view>
#include <system_error>
#include <utility>

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include "jointscan/core/errors.hpp"
#include "jointscan/core/input_file.hpp"
#include "jointscan/io/atomic_file.hpp"

namespace jointscan {
namespace {

// ---------------------------------------------------------------------------------- header

enum class Type { i8, u8, i16, u16, i32, u32, f32, f64 };

std::size_t type_size(Type t) {
  switch (t) {
    case Type::i8: case Type::u8: return 1;
    case Type::i16: case Type::u16: return 2;
    case Type::i32: case Type::u32: case Type::f32: return 4;
    case Type::f64: return 8;
  }
  return 0;
}

bool is_integer(Type t) { return t != Type::f32 && t != Type::f64; }

bool parse_type(const std::string& s, Type* t) {
  static const std::pair<const char*, Type> kNames[] = {
      {"char", Type::i8},     {"int8", Type::i8},     {"uchar", Type::u8},   {"uint8", Type::u8},
      {"short", Type::i16},   {"int16", Type::i16},   {"ushort", Type::u16}, {"uint16", Type::u16},
      {"int", Type::i32},     {"int32", Type::i32},   {"uint", Type::u32},   {"uint32", Type::u32},
      {"float", Type::f32},   {"float32", Type::f32}, {"double", Type::f64}, {"float64", Type::f64}};
  for (const auto& [name, type] : kNames)
    if (s == name) {
      *t = type;
      return true;
    }
  return false;
}

// Where a vertex property goes in the PointCloud.
enum class Slot { skip, x, y, z, nx, ny, nz, red, green, blue, confidence, label };

Slot vertex_slot(const std::string& name) {
  static const std::pair<const char*, Slot> kNames[] = {
      {"x", Slot::x},          {"y", Slot::y},           {"z", Slot::z},
      {"nx", Slot::nx},        {"ny", Slot::ny},         {"nz", Slot::nz},
      {"red", Slot::red},      {"green", Slot::green},   {"blue", Slot::blue},
      {"diffuse_red", Slot::red}, {"diffuse_green", Slot::green}, {"diffuse_blue", Slot::blue},
      {"confidence", Slot::confidence}, {"label", Slot::label}};
  for (const auto& [n, slot] : kNames)
    if (name == n) return slot;
  return Slot::skip;
}

struct Property {
  std::string name;
  bool is_list = false;
  Type count_type = Type::u8;  // lists only
  Type type = Type::f32;       // scalar type, or the list's value type
  Slot slot = Slot::skip;      // vertex element only
};

struct Element {
  std::string name;
  std::size_t count = 0;
  std::vector<Property> props;
};

enum class Format { ascii, binary_le, binary_be };

struct Header {
  Format format = Format::ascii;
  std::vector<Element> elements;
  int grid_rows = 0, grid_cols = 0;  // from `obj_info num_rows / num_cols`
  std::size_t data_offset = 0;
};

// The header read line by line: each kind of line adds to h.
struct HeaderReader {
  const std::string& path;
  Header h;
  std::set<std::string> property_names;  // of the current element (a set: headers may be long)
  bool have_format = false;

  [[noreturn]] void fail(int line, const std::string& what) const {
    throw InputError(located(path, line, what));
  }

  void format(std::istringstream& in, int line_no) {
    std::string fmt, version;
    in >> fmt >> version;
    if (fmt == "ascii") h.format = Format::ascii;
    else if (fmt == "binary_little_endian") h.format = Format::binary_le;
    else if (fmt == "binary_big_endian") h.format = Format::binary_be;
    else fail(line_no, "unsupported PLY format '" + fmt + "'");
    have_format = true;
  }

  void obj_info(std::istringstream& in) {
    std::string key;
    long value = 0;
    if (in >> key >> value) {
      if (key == "num_rows") h.grid_rows = static_cast<int>(value);
      if (key == "num_cols") h.grid_cols = static_cast<int>(value);
    }
  }

  void element(std::istringstream& in, const std::string& line, int line_no) {
    Element e;
    long long count = -1;
    if (!(in >> e.name >> count) || count < 0)
      fail(line_no, "malformed element line '" + line + "'");
    e.count = static_cast<std::size_t>(count);
    // The elements we interpret must be unique: a second vertex element would change the
    // vertex count after faces were checked against it.
    const bool interpreted = e.name == "vertex" || e.name == "face" || e.name == "range_grid";
    if (interpreted && std::any_of(h.elements.begin(), h.elements.end(),
                                   [&](const Element& other) { return other.name == e.name; }))
      fail(line_no, "a second '" + e.name + "' element");
    // Vertex indices are 32-bit (faces, range grid).
    if (e.name == "vertex" && count > std::numeric_limits<std::int32_t>::max())
      fail(line_no, "more vertices (" + std::to_string(count) + ") than 32-bit indices can address");
    h.elements.push_back(e);
    property_names.clear();
  }

  void property(std::istringstream& in, int line_no) {
    if (h.elements.empty()) fail(line_no, "property before any element");
    Property p;
    std::string type_name;
    in >> type_name;
    if (type_name == "list") {
      std::string count_name, value_name;
      in >> count_name >> value_name >> p.name;
      p.is_list = true;
      if (!parse_type(count_name, &p.count_type) || !is_integer(p.count_type))
        fail(line_no, "unsupported list count type '" + count_name + "'");
      if (!parse_type(value_name, &p.type))
        fail(line_no, "unsupported property type '" + value_name + "'");
    } else {
      in >> p.name;
      if (!parse_type(type_name, &p.type))
        fail(line_no, "unsupported property type '" + type_name + "'");
    }
    if (p.name.empty()) fail(line_no, "property without a name");
    Element& e = h.elements.back();
    if (!property_names.insert(p.name).second)
      fail(line_no, "property '" + p.name + "' appears twice in element '" + e.name + "'");
    if (e.name == "vertex") {
      p.slot = vertex_slot(p.name);
      if (p.slot != Slot::skip && p.is_list)
        fail(line_no, "vertex property '" + p.name + "' must not be a list");
    }
    e.props.push_back(p);
  }
};

Header parse_header(const std::string& path, std::string_view buf) {
  HeaderReader reader{path, {}, {}, false};
  if (buf.empty()) reader.fail(0, "empty file, not a PLY");
  if (buf.compare(0, 4, "ply\n") != 0 && buf.compare(0, 5, "ply\r\n") != 0)
    reader.fail(0, "not a PLY file (it does not start with the line 'ply')");
  std::size_t pos = 0;
  int line_no = 0;
  while (true) {
    const std::size_t eol = buf.find('\n', pos);
    if (eol == std::string::npos) reader.fail(0, "PLY header has no 'end_header' line (truncated?)");
    std::string line(buf.substr(pos, eol - pos));
    pos = eol + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream in(line);
    std::string word;
    in >> word;
    if (line_no == 1 || word.empty() || word == "comment") continue;
    if (word == "end_header") break;
    if (word == "format") reader.format(in, line_no);
    else if (word == "obj_info") reader.obj_info(in);
    else if (word == "element") reader.element(in, line, line_no);
    else if (word == "property") reader.property(in, line_no);
    // other header lines (obj_info keys we do not use, vendor extensions) are skipped
  }
  if (!reader.have_format) reader.fail(0, "PLY header has no 'format' line");
  reader.h.data_offset = pos;
  return std::move(reader.h);
}

// ------------------------------------------------------------------------------ data input

// Reads values from the binary body; `swap` for big-endian files on this little-endian host.
class BinaryInput {
 public:
  BinaryInput(std::string_view buf, std::size_t offset, bool swap)
      : p_(buf.data() + offset), end_(buf.data() + buf.size()), swap_(swap) {}
  std::size_t remaining() const { return static_cast<std::size_t>(end_ - p_); }
  bool has(std::size_t n) const { return remaining() >= n; }

  // Caller has checked has(type_size(t)).
  double value(Type t) {
    switch (t) {
      case Type::i8: return static_cast<std::int8_t>(*p_++);
      case Type::u8: return static_cast<std::uint8_t>(*p_++);
      case Type::i16: return get<std::int16_t>();
      case Type::u16: return get<std::uint16_t>();
      case Type::i32: return get<std::int32_t>();
      case Type::u32: return get<std::uint32_t>();
      case Type::f32: return get<float>();
      case Type::f64: return get<double>();
    }
    return 0;
  }
  bool only_whitespace_left() const {
    return std::all_of(p_, end_, [](char c) { return c == '\n' || c == '\r' || c == ' '; });
  }
  // Fixed-size records: where they start, the byte order, and skipping them.
  const char* position() const { return p_; }
  bool swapped() const { return swap_; }
  void advance(std::size_t n) { p_ += n; }

 private:
  template <typename T>
  T get_at(const char* at) const {
    char bytes[sizeof(T)];
    std::memcpy(bytes, at, sizeof(T));
    if (swap_) std::reverse(bytes, bytes + sizeof(T));
    T v;
    std::memcpy(&v, bytes, sizeof(T));
    return v;
  }
  template <typename T>
  T get() {
    const T v = get_at<T>(p_);
    p_ += sizeof(T);
    return v;
  }
  const char* p_;
  const char* end_;
  bool swap_;
};

// Whitespace-separated numbers of an ASCII body (line structure is not significant).
class AsciiInput {
 public:
  AsciiInput(std::string_view buf, std::size_t offset)
      : p_(buf.data() + offset), end_(buf.data() + buf.size()) {}
  std::size_t remaining() const { return static_cast<std::size_t>(end_ - p_); }

  // False at the end of the data, or (with the token in `bad`) for a token that is not a
  // number. `integer`: an integer property, parsed as such (faster; a token such as "1.0"
  // is then retried as a floating-point number).
  bool next(double* v, std::string* bad, bool integer = false) {
    while (p_ < end_ && is_space(*p_)) ++p_;
    if (p_ == end_) return false;
    const char* start = p_;
    if (*p_ == '+') ++p_;  // from_chars does not take a leading '+'
    if (integer) {
      // Plain decimal digits (list lengths, vertex indices: most of a range grid or face
      // list) parsed in place, about twice as fast as from_chars.
      std::uint64_t u = 0;
      const char* d = scan_digits(p_, &u);
      if (d > p_ && (d == end_ || is_space(*d))) {
        *v = static_cast<double>(u);
        p_ = d;
        return true;
      }
      long long i = 0;
      const auto [ptr, ec] = std::from_chars(p_, end_, i);
      if (ec == std::errc() && (ptr == end_ || is_space(*ptr))) {
        *v = static_cast<double>(i);
        p_ = ptr;
        return true;
      }
    }
    if (plain_decimal(v)) return true;
    const auto [ptr, ec] = std::from_chars(p_, end_, *v);
    if ((ec != std::errc() && ec != std::errc::result_out_of_range) ||
        (ptr < end_ && !is_space(*ptr))) {
      const char* stop = start;
      while (stop < end_ && !is_space(*stop) && stop - start < 20) ++stop;
      *bad = std::string(start, stop);
      return false;
    }
    // from_chars leaves the value unset when it over- or underflows; strtod gives +-inf
    // (such a vertex is then dropped as non-finite) or the nearest denormal / zero.
    if (ec == std::errc::result_out_of_range) *v = std::strtod(std::string(p_, ptr).c_str(), nullptr);
    p_ = ptr;
    return true;
  }
  bool only_whitespace_left() {
    while (p_ < end_ && is_space(*p_)) ++p_;
    return p_ == end_;
  }
  // The next token if it is plain decimal digits (at most 18) followed by whitespace or the
  // end; otherwise false with nothing consumed but whitespace.
  bool next_digits(std::uint64_t* v) {
    while (p_ < end_ && is_space(*p_)) ++p_;
    std::uint64_t u = 0;
    const char* d = scan_digits(p_, &u);
    if (d == p_ || (d < end_ && !is_space(*d))) return false;
    *v = u;
    p_ = d;
    return true;
  }
  const char* position() const { return p_; }
  void rewind(const char* to) { p_ = to; }

 private:
  static bool is_space(char c) { return c == ' ' || c == '\n' || c == '\r' || c == '\t'; }
  // A token [-]digits[.digits] (a scanner's usual output) whose digits, read as one integer
  // m, stay below 2^53, with at most 22 after the point: its value m / 10^f is then exactly
  // the correctly rounded double that from_chars gives, since m and 10^f are both exact
  // doubles and one IEEE division rounds correctly (Clinger 1990). Several times faster
  // than from_chars; anything else (exponents, long mantissas) is left to it, with nothing
  // consumed.
  bool plain_decimal(double* v) {
    static constexpr double kPow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                        1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                        1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
    const char* d = p_;
    const bool negative = d < end_ && *d == '-';
    if (negative) ++d;
    std::uint64_t m = 0;  // wraps past 19 digits, which are then rejected below
    const char* whole = d;
    for (; d < end_ && static_cast<unsigned>(*d - '0') < 10; ++d) m = 10 * m + (*d - '0');
    const long whole_digits = d - whole;
    long fraction = 0;
    if (d < end_ && *d == '.') {
      const char* after_point = ++d;
      for (; d < end_ && static_cast<unsigned>(*d - '0') < 10; ++d) m = 10 * m + (*d - '0');
      fraction = d - after_point;
    }
    const long digits = whole_digits + fraction;
    if (digits == 0 || digits > 19 || (d < end_ && !is_space(*d)) ||
        m >= (std::uint64_t{1} << 53) || fraction > 22)
      return false;
    const double x = static_cast<double>(m) / kPow10[fraction];
    *v = negative ? -x : x;
    p_ = d;
    return true;
  }
  // The plain decimal digits from `from` on (at most 18, so that they fit): their value, and
  // where they end (`from` when there are none).
  const char* scan_digits(const char* from, std::uint64_t* value) const {
    const char* d = from;
    std::uint64_t u = 0;
    while (d < end_ && d - from < 18 && static_cast<unsigned>(*d - '0') < 10) u = 10 * u + (*d++ - '0');
    *value = u;
    return d;
  }
  const char* p_;
  const char* end_;
};

// Reads the whole body, element by element, into the cloud. Input is BinaryInput or
// AsciiInput; `read(Type, double*)` returns false on truncation and throws on garbage.
template <typename Input>
class BodyReader {
 public:
  BodyReader(const std::string& path, const Header& h, Input in, const PlyReadOptions& options)
      : path_(path), h_(h), in_(in), options_(options) {}

  PointCloud read() {
    PointCloud cloud;
    std::size_t vertex_count = 0;
    bool have_vertices = false;
    for (const Element& e : h_.elements) {
      if (e.name == "vertex") {
        read_vertices(e, &cloud);
        if (options_.vertices_only) return cloud;
        vertex_count = e.count;
        have_vertices = true;
      } else if (e.name == "face") {
        if (!have_vertices) fail("the face element comes before the vertex element");
        read_faces(e, vertex_count, &cloud);
      } else if (e.name == "range_grid") {
        if (!have_vertices) fail("the range_grid element comes before the vertex element");
        read_grid(e, vertex_count, &cloud);
      } else {
        skip_element(e);
      }
    }
    if (!in_.only_whitespace_left())
      fail("more data after the last element than the header declares (counts do not match)");
    return cloud;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(located(path_, 0, what));
  }
  [[noreturn]] void truncated(const Element& e, std::size_t i) const {
    fail("truncated data: the header declares " + std::to_string(e.count) + " " + e.name +
         " items but the data ends in item " + std::to_string(i));
  }

  // A guard before allocating: every item needs at least one byte (ASCII: number + space).
  void check_plausible(const Element& e) const {
    std::size_t min_item = 0;
    for (const Property& p : e.props) min_item += p.is_list ? type_size(p.count_type) : type_size(p.type);
    if constexpr (std::is_same_v<Input, AsciiInput>) min_item = e.props.empty() ? 0 : 2 * e.props.size() - 1;
    if (min_item > 0 && e.count > in_.remaining() / min_item + 1) truncated(e, in_.remaining() / min_item);
  }

  bool value(Type t, double* v) {
    if constexpr (std::is_same_v<Input, AsciiInput>) {
      std::string bad;
      if (in_.next(v, &bad, is_integer(t))) return true;
      if (!bad.empty()) fail("'" + bad + "' is not a number");
      return false;
    } else {
      if (!in_.has(type_size(t))) return false;
      *v = in_.value(t);
      return true;
    }
  }

  // A list's length, checked to be a non-negative whole number.
  bool list_length(const Property& p, std::size_t* n) {
    double v;
    if (!value(p.count_type, &v)) return false;
    if (!(v >= 0) || v != std::floor(v) || v > 1e9) fail("bad list length " + std::to_string(v));
    *n = static_cast<std::size_t>(v);
    return true;
  }

  void skip_property(const Element& e, std::size_t i, const Property& p) {
    double v;
    std::size_t n = 1;
    if (p.is_list && !list_length(p, &n)) truncated(e, i);
    for (std::size_t k = 0; k < n; ++k)
      if (!value(p.type, &v)) truncated(e, i);
  }

  // A property-less element occupies no bytes, whatever its count: nothing to read.
  void skip_element(const Element& e) {
    if (e.props.empty()) return;
    check_plausible(e);
    for (std::size_t i = 0; i < e.count; ++i)
      for (const Property& p : e.props) skip_property(e, i, p);
  }

  void read_vertices(const Element& e, PointCloud* c) {
    bool has[12] = {};
    for (const Property& p : e.props) has[static_cast<int>(p.slot)] = true;
    if (!has[int(Slot::x)] || !has[int(Slot::y)] || !has[int(Slot::z)])
      fail("the vertex element has no x, y and z properties");
    check_plausible(e);
    c->points.resize(e.count);
    const bool normals = has[int(Slot::nx)] && has[int(Slot::ny)] && has[int(Slot::nz)];
    const bool colors = has[int(Slot::red)] && has[int(Slot::green)] && has[int(Slot::blue)];
    if (normals) c->normals.resize(e.count);
    if (colors) c->colors.resize(e.count);
    if (has[int(Slot::confidence)]) c->confidence.resize(e.count);
    if (has[int(Slot::label)]) c->labels.resize(e.count);
    if constexpr (std::is_same_v<Input, BinaryInput>) {
      if (read_fixed_size_vertices(e, normals, colors, c)) return;
    }
    for (std::size_t i = 0; i < e.count; ++i) {
      for (const Property& p : e.props) {
        if (p.slot == Slot::skip) {
          skip_property(e, i, p);
          continue;
        }
        double v;
        if (!value(p.type, &v)) truncated(e, i);
        store(p.slot, p.type, v, i, normals, colors, c);
      }
    }
  }

  // Binary vertices without list properties are fixed-size records: one bounds check for the
  // whole element, then each used property copied as one strided column, its type and
  // destination resolved once per column, not per vertex (the fast path, > 5 M vertices/s).
  bool read_fixed_size_vertices(const Element& e, bool normals, bool colors, PointCloud* c) {
    std::size_t stride = 0;
    std::vector<std::pair<std::size_t, const Property*>> used;
    for (const Property& p : e.props) {
      if (p.is_list) return false;
      if (p.slot != Slot::skip) used.emplace_back(stride, &p);
      stride += type_size(p.type);
    }
    if (e.count > in_.remaining() / stride) truncated(e, in_.remaining() / stride);
    if (e.count == 0) return true;
    const char* base = in_.position();
    const bool swap = in_.swapped();
    for (const auto& used_column : used) {
      const std::size_t offset = used_column.first;  // a plain variable: lambdas capture it
      const Property* p = used_column.second;
      const Slot slot = p->slot;
      const Type type = p->type;
      if ((slot == Slot::nx || slot == Slot::ny || slot == Slot::nz) && !normals) continue;
      if ((slot == Slot::red || slot == Slot::green || slot == Slot::blue) && !colors) continue;
      with_value_type(type, [&](auto zero) {
        using T = decltype(zero);
        auto column = [&](auto put) {
          if (swap) copy_column<T, true>(base + offset, stride, e.count, put);
          else copy_column<T, false>(base + offset, stride, e.count, put);
        };
        switch (slot) {
          case Slot::x: case Slot::y: case Slot::z: {
            double* out = c->points.front().data() + (static_cast<int>(slot) - static_cast<int>(Slot::x));
            column([out](std::size_t i, T v) { out[3 * i] = static_cast<double>(v); });
            break;
          }
          case Slot::nx: case Slot::ny: case Slot::nz: {
            double* out = c->normals.front().data() + (static_cast<int>(slot) - static_cast<int>(Slot::nx));
            column([out](std::size_t i, T v) { out[3 * i] = static_cast<double>(v); });
            break;
          }
          case Slot::red: case Slot::green: case Slot::blue: {
            const int k = static_cast<int>(slot) - static_cast<int>(Slot::red);
            column([c, k, type](std::size_t i, T v) { c->colors[i][k] = color_byte(type, v); });
            break;
          }
          case Slot::confidence:
            column([c](std::size_t i, T v) { c->confidence[i] = static_cast<float>(v); });
            break;
          case Slot::label:
            column([this, c](std::size_t i, T v) { c->labels[i] = label(static_cast<double>(v), i); });
            break;
          case Slot::skip: break;
        }
      });
    }
    in_.advance(e.count * stride);
    return true;
  }

  // Calls fn(T{}) with the C++ type of a PLY property type.
  template <typename Fn>
  static void with_value_type(Type t, Fn fn) {
    switch (t) {
      case Type::i8: fn(std::int8_t{}); break;
      case Type::u8: fn(std::uint8_t{}); break;
      case Type::i16: fn(std::int16_t{}); break;
      case Type::u16: fn(std::uint16_t{}); break;
      case Type::i32: fn(std::int32_t{}); break;
      case Type::u32: fn(std::uint32_t{}); break;
      case Type::f32: fn(float{}); break;
      case Type::f64: fn(double{}); break;
    }
  }

  // put(i, value) for the T at `first + i * stride`, i < n (byte-swapped if kSwap).
  template <typename T, bool kSwap, typename Put>
  static void copy_column(const char* first, std::size_t stride, std::size_t n, Put put) {
    for (std::size_t i = 0; i < n; ++i, first += stride) {
      char bytes[sizeof(T)];
      std::memcpy(bytes, first, sizeof(T));
      if constexpr (kSwap) std::reverse(bytes, bytes + sizeof(T));
      T v;
      std::memcpy(&v, bytes, sizeof(T));
      put(i, v);
    }
  }

  void store(Slot slot, Type type, double v, std::size_t i, bool normals, bool colors,
             PointCloud* c) const {
    switch (slot) {
      case Slot::x: c->points[i].x() = v; break;
      case Slot::y: c->points[i].y() = v; break;
      case Slot::z: c->points[i].z() = v; break;
      case Slot::nx: if (normals) c->normals[i].x() = v; break;
      case Slot::ny: if (normals) c->normals[i].y() = v; break;
      case Slot::nz: if (normals) c->normals[i].z() = v; break;
      case Slot::red: if (colors) c->colors[i][0] = color_byte(type, v); break;
      case Slot::green: if (colors) c->colors[i][1] = color_byte(type, v); break;
      case Slot::blue: if (colors) c->colors[i][2] = color_byte(type, v); break;
      case Slot::confidence: c->confidence[i] = static_cast<float>(v); break;
      case Slot::label: c->labels[i] = label(v, i); break;
      case Slot::skip: break;
    }
  }

  // Colors stored as floats are in [0, 1]; as integers in [0, 255]. Clamped before rounding
  // (NaN as 0), so that any stored value gives a byte.
  static std::uint8_t color_byte(Type t, double v) {
    if (!is_integer(t)) v *= 255.0;
    if (!(v > 0.0)) return 0;
    return static_cast<std::uint8_t>(std::lround(std::min(v, 255.0)));
  }

  // Vertex i's label: a whole number in the int32 range (anything else has no int value).
  std::int32_t label(double v, std::size_t i) const {
    if (!(v >= std::numeric_limits<std::int32_t>::min() && v <= std::numeric_limits<std::int32_t>::max()) ||
        v != std::floor(v))
      fail("vertex " + std::to_string(i) + " has label " + std::to_string(v) +
           ", not a whole number in the 32-bit integer range");
    return static_cast<std::int32_t>(v);
  }

  // The vertex index of a list entry, checked against the vertex count.
  std::int32_t vertex_index(double v, std::size_t vertex_count, const Element& e, std::size_t i) {
    if (!(v >= 0) || v != std::floor(v) || v >= static_cast<double>(vertex_count))
      fail(e.name + " item " + std::to_string(i) + " refers to vertex " + std::to_string(v) +
           " but there are " + std::to_string(vertex_count) + " vertices");
    return static_cast<std::int32_t>(v);
  }

  static bool is_index_list(const Property& p) {
    return p.is_list && (p.name == "vertex_indices" || p.name == "vertex_index");
  }

  // Calls `use(i, values)` with the raw entries of item i's vertex-index list (faces and the
  // range grid store their indices this way); every other property of the item is skipped.
  template <typename Use>
  void for_each_index_list(const Element& e, Use use, std::size_t first = 0) {
    if (e.props.empty()) return;  // no bytes, whatever the count
    std::vector<double> values;
    std::vector<char> index_list;  // per property, decided once per element
    for (const Property& p : e.props) index_list.push_back(is_index_list(p));
    for (std::size_t i = first; i < e.count; ++i) {
      for (std::size_t k_prop = 0; k_prop < e.props.size(); ++k_prop) {
        const Property& p = e.props[k_prop];
        if (!index_list[k_prop]) {
          skip_property(e, i, p);
          continue;
        }
        std::size_t n;
        if (!list_length(p, &n)) truncated(e, i);
        values.clear();  // grown as read, so a bogus length cannot allocate past the data
        for (std::size_t k = 0; k < n; ++k) {
          double v;
          if (!value(p.type, &v)) truncated(e, i);
          values.push_back(v);
        }
        use(i, values);
      }
    }
  }

  static bool has_index_list(const Element& e) {
    return std::any_of(e.props.begin(), e.props.end(), is_index_list);
  }

  void read_faces(const Element& e, std::size_t vertex_count, PointCloud* c) {
    if (!has_index_list(e)) {  // no vertex indices, no faces
      skip_element(e);
      return;
    }
    check_plausible(e);  // each face takes at least a byte: the reserve is bounded by the file
    c->faces.reserve(c->faces.size() + e.count);
    std::vector<std::int32_t> polygon;
    for_each_index_list(e, [&](std::size_t i, const std::vector<double>& values) {
      polygon.resize(values.size());
      for (std::size_t k = 0; k < values.size(); ++k)
        polygon[k] = vertex_index(values[k], vertex_count, e, i);
      for (std::size_t k = 2; k < polygon.size(); ++k)  // fan
        c->faces.emplace_back(polygon[0], polygon[k - 1], polygon[k]);
    });
  }

  // Stanford range grid: one list per cell, empty for no return, else the vertex index.
  void read_grid(const Element& e, std::size_t vertex_count, PointCloud* c) {
    const bool shaped = h_.grid_rows > 0 && h_.grid_cols > 0 &&
                        static_cast<std::size_t>(h_.grid_rows) * h_.grid_cols == e.count;
    // Without num_rows x num_cols matching the count, or without vertex indices, the grid is
    // meaningless.
    if (!shaped || !has_index_list(e)) {
      skip_element(e);
      return;
    }
    check_plausible(e);  // each cell takes at least a byte: the grid is bounded by the file
    c->grid.assign(e.count, -1);
    std::size_t i = 0;
    if constexpr (std::is_same_v<Input, AsciiInput>) {
      // The usual ASCII grid, cells "0" or "1 index" in plain digits, read in one tight loop
      // (the generic reader takes 3/4 of a Stanford scan's reading time over its 200k cells);
      // from the first cell that is anything else on, the generic reader takes over.
      if (e.props.size() == 1 && is_index_list(e.props[0])) {
        for (; i < e.count; ++i) {
          const char* cell = in_.position();
          std::uint64_t n = 0, v = 0, more = 0;
          if (!in_.next_digits(&n)) break;
          if (n == 0) continue;
          bool plain = in_.next_digits(&v);
          for (std::uint64_t k = 1; plain && k < n; ++k) plain = in_.next_digits(&more);
          if (!plain) {
            in_.rewind(cell);
            break;
          }
          c->grid[i] = vertex_index(static_cast<double>(v), vertex_count, e, i);
        }
      }
    }
    for_each_index_list(
        e,
        [&](std::size_t i, const std::vector<double>& values) {
          if (!values.empty()) c->grid[i] = vertex_index(values[0], vertex_count, e, i);
        },
        i);
    c->grid_rows = h_.grid_rows;
    c->grid_cols = h_.grid_cols;
  }

  const std::string& path_;
  const Header& h_;
  Input in_;
  PlyReadOptions options_;
};

// Removes NaN/inf vertices, keeping faces and grid consistent. Returns how many went.
std::size_t drop_nonfinite(PointCloud* c) {
  const std::size_t n = c->points.size();
  std::vector<std::int32_t> new_index(n, -1);
  std::size_t kept = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (c->points[i].allFinite()) new_index[i] = static_cast<std::int32_t>(kept++);
  if (kept == n) return 0;
  auto compact = [&](auto& v) {
    if (v.size() != n) return;
    for (std::size_t i = 0; i < n; ++i)
      if (new_index[i] >= 0) v[new_index[i]] = v[i];
    v.resize(kept);
  };
  compact(c->points);
  compact(c->normals);
  compact(c->colors);
  compact(c->confidence);
  compact(c->labels);
  std::vector<Eigen::Vector3i> faces;
  for (const auto& f : c->faces) {
    const Eigen::Vector3i g(new_index[f[0]], new_index[f[1]], new_index[f[2]]);
    if (g.minCoeff() >= 0) faces.push_back(g);
  }
  c->faces = std::move(faces);
  for (auto& cell : c->grid)
    if (cell >= 0) cell = new_index[cell];
  return n - kept;
}

// The whole file, read with read(2) into a buffer of the size fstat gave. Not mapped: a file
// truncated while mapped (a scan rewritten by another program as it is read) raises SIGBUS
// at the first access past its new end, where read(2) just returns fewer bytes, reported as
// an InputError. The buffer is an anonymous mapping filled in advance (MAP_POPULATE): one
// page-table fill instead of a fault per page, as the file mapping had.
// Measured on a 1M-point binary PLY (36 MB: x y z double, normals float; in the page cache),
// medians of 15 on the 2-core development VM under load. read_ply: 117-128 ms with the file
// mapped (the reader before), 176 ms with this buffer. Reading plus parse_ply alone: file
// mapping 41 ms, this buffer 91 ms, new char[] + read 134 ms, a zero-filled std::string + read
// 227 ms. The copy out of the page cache is the difference.
class FileBytes {
 public:
  explicit FileBytes(const std::string& path) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw InputError(located(path, 0, "no such file"));
    // No size limit beyond memory: what is read from the bytes is bounded by them.
    check_input_file(path, "a PLY file", std::numeric_limits<std::uintmax_t>::max());
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw InputError(located(path, 0, std::string("cannot open: ") + std::strerror(errno)));
    try {
      read_all(fd, path);
    } catch (...) {
      ::close(fd);
      throw;
    }
    ::close(fd);
  }
  ~FileBytes() {
    if (data_) ::munmap(data_, size_);
  }
  FileBytes(const FileBytes&) = delete;
  FileBytes& operator=(const FileBytes&) = delete;
  std::string_view bytes() const { return {data_ ? data_ : "", size_}; }

 private:
  void read_all(int fd, const std::string& path) {
    struct stat st;
    if (::fstat(fd, &st) != 0) throw InputError(located(path, 0, "cannot read its size"));
    const auto size = static_cast<std::size_t>(st.st_size);
    if (size == 0) return;
    void* p = ::mmap(nullptr, size, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_POPULATE, -1, 0);
    if (p == MAP_FAILED) throw InputError(located(path, 0, "too large to read into memory"));
    data_ = static_cast<char*>(p);
    size_ = size;
    for (std::size_t got = 0; got < size;) {
      const ssize_t n = ::read(fd, data_ + got, size - got);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) throw InputError(located(path, 0, std::string("read error: ") + std::strerror(errno)));
      if (n == 0)
        throw InputError(located(path, 0, "shrank while it was read (" + std::to_string(size) +
                                              " bytes when opened, " + std::to_string(got) + " read)"));
      got += static_cast<std::size_t>(n);
    }
  }

  char* data_ = nullptr;
  std::size_t size_ = 0;
};

// ----------------------------------------------------------------------------- data output

class Writer {
 public:
  explicit Writer(PlyEncoding enc) : enc_(enc) {}
  template <typename T>
  void put(T v) {
    if (enc_ == PlyEncoding::ascii) {
      char text[32];
      const auto r = std::to_chars(text, text + sizeof text, v);
      out_.append(text, r.ptr);
      out_ += ' ';
      return;
    }
    char bytes[sizeof(T)];
    std::memcpy(bytes, &v, sizeof(T));
    if (enc_ == PlyEncoding::binary_big_endian) std::reverse(bytes, bytes + sizeof(T));
    out_.append(bytes, sizeof(T));
  }
  void put_byte(std::uint8_t v) {
    if (enc_ == PlyEncoding::ascii) put(static_cast<int>(v));
    else out_ += static_cast<char>(v);
  }
  void end_item() {
    if (enc_ == PlyEncoding::ascii) out_.back() = '\n';
  }
  std::string& text() { return out_; }

 private:
  PlyEncoding enc_;
  std::string out_;
};

}  // namespace

PointCloud read_ply(const std::string& path, PlyReadStats* stats, const PlyReadOptions& options) {
  const FileBytes file(path);
  return parse_ply(file.bytes(), path, stats, options);
}

PointCloud parse_ply(std::string_view bytes, const std::string& source, PlyReadStats* stats,
                     const PlyReadOptions& options) {
  // Every allocation is bounded by a small multiple of the input size (docs/robustness.md);
  // should one still fail, it is this input that cannot be read, not an internal error.
  return read_with_memory_errors_as_input_errors(source, [&] {
    const Header h = parse_header(source, bytes);
    PointCloud cloud;
    if (h.format == Format::ascii)
      cloud = BodyReader<AsciiInput>(source, h, AsciiInput(bytes, h.data_offset), options).read();
    else
      cloud = BodyReader<BinaryInput>(
                  source, h, BinaryInput(bytes, h.data_offset, h.format == Format::binary_be), options)
                  .read();
    PlyReadStats s;
    s.vertices_in_file = cloud.points.size();
    s.dropped_nonfinite = drop_nonfinite(&cloud);
    if (stats) *stats = s;
    return cloud;
  });
}

void write_ply(const std::string& path, const PointCloud& c, PlyEncoding encoding) {
  const std::size_t n = c.points.size();
  const bool normals = c.normals.size() == n && n > 0;
  const bool colors = c.colors.size() == n && n > 0;
  const bool confidence = c.confidence.size() == n && n > 0;
  const bool labels = c.labels.size() == n && n > 0;
  const bool grid = c.has_grid() && c.grid.size() == static_cast<std::size_t>(c.grid_rows) * c.grid_cols;

  std::string header = "ply\nformat ";
  header += encoding == PlyEncoding::ascii                  ? "ascii"
            : encoding == PlyEncoding::binary_big_endian ? "binary_big_endian"
                                                         : "binary_little_endian";
  header += " 1.0\ncomment written by jointscan\n";
  if (grid)
    header += "obj_info num_cols " + std::to_string(c.grid_cols) + "\nobj_info num_rows " +
              std::to_string(c.grid_rows) + "\n";
  header += "element vertex " + std::to_string(n) + "\n";
  header += "property double x\nproperty double y\nproperty double z\n";
  if (normals) header += "property float nx\nproperty float ny\nproperty float nz\n";
  if (colors) header += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (confidence) header += "property float confidence\n";
  if (labels) header += "property int label\n";
  if (!c.faces.empty())
    header += "element face " + std::to_string(c.faces.size()) +
              "\nproperty list uchar int vertex_indices\n";
  if (grid)
    header += "element range_grid " + std::to_string(c.grid.size()) +
              "\nproperty list uchar int vertex_indices\n";
  header += "end_header\n";

  Writer w(encoding);
  w.text() = header;
  for (std::size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) w.put(c.points[i][k]);
    if (normals)
      for (int k = 0; k < 3; ++k) w.put(static_cast<float>(c.normals[i][k]));
    if (colors)
      for (int k = 0; k < 3; ++k) w.put_byte(c.colors[i][k]);
    if (confidence) w.put(c.confidence[i]);
    if (labels) w.put(c.labels[i]);
    w.end_item();
  }
  for (const auto& f : c.faces) {
    w.put_byte(3);
    for (int k = 0; k < 3; ++k) w.put(static_cast<std::int32_t>(f[k]));
    w.end_item();
  }
  if (grid)
    for (const std::int32_t cell : c.grid) {
      w.put_byte(cell >= 0 ? 1 : 0);
      if (cell >= 0) w.put(cell);
      w.end_item();
    }
  write_file_atomically(path, [&](std::ostream& out) { out << w.text(); }, true);
}

}  // namespace jointscan
