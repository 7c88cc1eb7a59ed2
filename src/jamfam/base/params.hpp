// Self-describing parameters. Each *Params struct lists its fields once,
//
//   template <class Self, class V> static void fields(Self& s, V&& v) {
//     v.num("dt_start", s.dt_start, gt(0.0));          // a number with its bound
//     v.integer("n_delay", s.n_delay, ge(0));          // an integer with its bound
//     v.integer("seed_lo", s.seed_lo, ge(0));          //   (any integer type: int, long, uint64_t)
//     v.list("gammas", s.gammas, closed(-1e3, 1e3));   // a std::vector<double>, each element bounded
//     v.choice("finish", s.finish, to_string, parse);  // an enum as its name
//     v.boolean("mirror", s.mirror);                   // a bool as JSON true / false
//     v.nested("fire", s.fire);                        // another Params
//     v.note("time_unit", "sqrt(m sigma_S^2 / eps)");  // a constant written to JSON only
//   }
//
// and, where fields constrain each other, `void relations(const Require& need) const`.
// From that one list come params_validate (every bound, finite numbers, then relations;
// InvalidArgument naming the struct and the field), params_to_json (every field, nested
// ones as objects, lists as arrays: what outputs record as provenance) and params_from_json
// (the inverse; a missing field keeps its default, an unknown field, a wrong type, an
// integer out of its type's range (a negative seed) or a bad value is a FormatError naming
// it), so provenance round-trips: from_json(to_json(p)) == p. A list element out of bound is
// named with its index ("gammas[2] must be ..."); integer bounds are checked in double, exact
// below 2^53.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "jamfam/base/errors.hpp"

namespace jamfam {

// A closed or open bound on one side; both sides form the interval a field must lie in.
struct Bound {
  double lo = -INFINITY, hi = INFINITY;
  bool lo_open = false, hi_open = false;
  bool contains(double v) const { return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi); }
  std::string describe() const {
    std::ostringstream o;
    o.precision(6);
    if (std::isinf(lo) && std::isinf(hi)) return "finite";
    if (std::isinf(hi)) {
      o << (lo_open ? "> " : ">= ") << lo;
      return o.str();
    }
    if (std::isinf(lo)) {
      o << (hi_open ? "< " : "<= ") << hi;
      return o.str();
    }
    o << "in " << (lo_open ? "(" : "[") << lo << ", " << hi << (hi_open ? ")" : "]");
    return o.str();
  }
};
inline Bound gt(double lo) { return {lo, INFINITY, true, false}; }
inline Bound ge(double lo) { return {lo, INFINITY, false, false}; }
inline Bound open(double lo, double hi) { return {lo, hi, true, true}; }
inline Bound closed(double lo, double hi) { return {lo, hi, false, false}; }
inline Bound open_closed(double lo, double hi) { return {lo, hi, true, false}; }
inline Bound closed_open(double lo, double hi) { return {lo, hi, false, true}; }
inline Bound finite() { return {}; }

// need(ok, "message") in relations(): throws InvalidArgument("<Struct>: message").
struct Require {
  const char* type;
  void operator()(bool ok, const std::string& what) const {
    if (!ok) throw InvalidArgument(std::string(type) + ": " + what);
  }
};

namespace params_detail {
template <class T>
std::string str(T v) {
  std::ostringstream o;
  o.precision(17);
  o << v;
  return o.str();
}

struct Validator {
  const char* type;
  std::string prefix;
  void fail(const std::string& name, const std::string& what) const {
    throw InvalidArgument(std::string(type) + ": " + prefix + name + " " + what);
  }
  void num(const char* name, double v, Bound b) const {
    if (!std::isfinite(v) || !b.contains(v)) fail(name, "must be " + b.describe() + ", got " + str(v));
  }
  template <class I>
  void integer(const char* name, I v, Bound b) const {
    if (!b.contains(static_cast<double>(v))) fail(name, "must be " + b.describe() + ", got " + str(v));
  }
  void list(const char* name, const std::vector<double>& v, Bound b) const {
    for (std::size_t k = 0; k < v.size(); ++k)
      if (!std::isfinite(v[k]) || !b.contains(v[k]))
        fail(std::string(name) + "[" + std::to_string(k) + "]",
             "must be " + b.describe() + ", got " + str(v[k]));
  }
  template <class E, class ToS, class Parse>
  void choice(const char*, const E&, ToS, Parse) const {}
  void boolean(const char*, bool) const {}
  template <class P>
  void nested(const char*, const P& p) const;
  void note(const char*, const char*) const {}
};

struct Writer {
  nlohmann::json& j;
  void num(const char* name, double v, Bound) const { j[name] = v; }
  template <class I>
  void integer(const char* name, I v, Bound) const {
    j[name] = v;
  }
  void list(const char* name, const std::vector<double>& v, Bound) const { j[name] = v; }
  template <class E, class ToS, class Parse>
  void choice(const char* name, const E& e, ToS to_s, Parse) const {
    j[name] = to_s(e);
  }
  void boolean(const char* name, bool b) const { j[name] = b; }
  template <class P>
  void nested(const char* name, const P& p) const;
  void note(const char* name, const char* text) const { j[name] = text; }
};

struct Reader {
  const nlohmann::json& j;
  std::string ctx;
  const nlohmann::json* get(const char* name) const {
    auto it = j.find(name);
    return it == j.end() ? nullptr : &*it;
  }
  [[noreturn]] void fail(const char* name, const std::string& what) const {
    throw FormatError(ctx + "." + name + ": " + what);
  }
  void num(const char* name, double& v, Bound) const {
    if (auto* e = get(name)) {
      if (!e->is_number()) fail(name, "not a number");
      v = e->get<double>();
    }
  }
  template <class I>
  void integer(const char* name, I& v, Bound) const {
    if (auto* e = get(name)) {
      if (!e->is_number_integer()) fail(name, "not an integer");
      const bool fits = e->is_number_unsigned() ? std::in_range<I>(e->get<std::uint64_t>())
                                                : std::in_range<I>(e->get<std::int64_t>());
      if (!fits) fail(name, "integer " + e->dump() + " out of range");
      v = e->get<I>();
    }
  }
  void list(const char* name, std::vector<double>& v, Bound) const {
    if (auto* e = get(name)) {
      if (!e->is_array()) fail(name, "not a list of numbers");
      std::vector<double> out;
      for (const auto& x : *e) {
        if (!x.is_number()) fail(name, "not a list of numbers");
        out.push_back(x.get<double>());
      }
      v = std::move(out);
    }
  }
  template <class E, class ToS, class Parse>
  void choice(const char* name, E& e, ToS, Parse parse) const {
    if (auto* x = get(name)) {
      if (!x->is_string()) fail(name, "not a string");
      try {
        e = parse(x->get<std::string>());
      } catch (const InvalidArgument& err) {
        fail(name, err.what());
      }
    }
  }
  void boolean(const char* name, bool& b) const {
    if (auto* x = get(name)) {
      if (!x->is_boolean()) fail(name, "not true or false");
      b = x->get<bool>();
    }
  }
  template <class P>
  void nested(const char* name, P& p) const;
  // A note is a constant of this jamfam (e.g. FIRE's variant): a record may repeat it, but a
  // different value asks for something this jamfam does not do.
  void note(const char* name, const char* value) const {
    if (auto* x = get(name); x && (!x->is_string() || x->get<std::string>() != value))
      fail(name, std::string("is fixed to \"") + value + "\" in this jamfam, got " + x->dump());
  }
};

// Every key of j must be a field (or note) of P: a misspelt field is not silently ignored.
struct KeyLister {
  std::vector<std::string>& keys;
  void num(const char* n, double, Bound) const { keys.push_back(n); }
  template <class I>
  void integer(const char* n, I, Bound) const {
    keys.push_back(n);
  }
  void list(const char* n, const std::vector<double>&, Bound) const { keys.push_back(n); }
  template <class E, class ToS, class Parse>
  void choice(const char* n, const E&, ToS, Parse) const {
    keys.push_back(n);
  }
  void boolean(const char* n, bool) const { keys.push_back(n); }
  template <class P>
  void nested(const char* n, const P&) const {
    keys.push_back(n);
  }
  void note(const char* n, const char*) const { keys.push_back(n); }
};
}  // namespace params_detail

// Validate every field's bound, then the struct's relations (if it has any), recursively.
template <class P>
void params_validate(const P& p, const std::string& prefix = "") {
  params_detail::Validator v{P::kName, prefix};
  P::fields(p, v);
  if constexpr (requires { p.relations(Require{P::kName}); }) p.relations(Require{P::kName});
}

template <class P>
nlohmann::json params_to_json(const P& p) {
  nlohmann::json j = nlohmann::json::object();
  params_detail::Writer w{j};
  P::fields(p, w);
  return j;
}

// Read the fields present in j into p (absent ones keep p's values), then validate.
template <class P>
void params_from_json(P& p, const nlohmann::json& j, const std::string& ctx = P::kName) {
  if (!j.is_object()) throw FormatError(ctx + ": not an object");
  std::vector<std::string> keys;
  P::fields(p, params_detail::KeyLister{keys});
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::find(keys.begin(), keys.end(), it.key()) == keys.end())
      throw FormatError(ctx + ": unknown field '" + it.key() + "'");
  params_detail::Reader r{j, ctx};
  P::fields(p, r);
  try {
    params_validate(p);
  } catch (const InvalidArgument& e) {
    throw FormatError(ctx + ": " + e.what());
  }
}

// "FIELD = OLD, now NEW" for the first field in which two params objects (params_to_json)
// differ, FIELD a JSON pointer such as /finish or /fire/f_tol: for messages refusing a run
// whose params differ from those a file was made with.
inline std::string params_difference(const nlohmann::json& was, const nlohmann::json& now) {
  const nlohmann::json d = nlohmann::json::diff(was, now);
  const std::string field = d.empty() ? std::string("?") : d[0].value("path", std::string("?"));
  const auto at = [&](const nlohmann::json& j) {
    const nlohmann::json::json_pointer ptr(field == "?" ? "" : field);
    return j.contains(ptr) ? j[ptr] : nlohmann::json("(absent)");
  };
  return field + " = " + at(was).dump() + ", now " + at(now).dump();
}

namespace params_detail {
template <class P>
void Validator::nested(const char* name, const P& p) const {
  params_validate(p, prefix + name + ".");
}
template <class P>
void Writer::nested(const char* name, const P& p) const {
  j[name] = params_to_json(p);
}
template <class P>
void Reader::nested(const char* name, P& p) const {
  if (auto* e = get(name)) params_from_json(p, *e, ctx + "." + name);
}
}  // namespace params_detail

}  // namespace jamfam
