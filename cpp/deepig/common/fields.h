// A struct's fields as a table (docs/architecture.md, "Config declared once"): each entry
// is a field's Python name, a reference to it and a one-line doc. The C++ struct's
// member initialisers are the only place a default is written; the bindings define one
// Python property (or one trainer option) per entry, and Python's CONFIG_FIELDS and
// TABLE_I read the defaults from a default-constructed struct through the same table.
#ifndef DEEPIG_COMMON_FIELDS_H_
#define DEEPIG_COMMON_FIELDS_H_

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

namespace deepig {

template <typename S>
struct FieldSpec {
  // The field of a struct, as a function (a captureless lambda) returning a reference.
  using Ref = std::variant<int& (*)(S&), int64_t& (*)(S&), uint64_t& (*)(S&), double& (*)(S&),
                           bool& (*)(S&), std::string& (*)(S&)>;
  const char* name;
  Ref ref;
  const char* doc;
};

// Finds a field by name (nullptr when there is none).
template <typename S>
const FieldSpec<S>* FindField(const std::vector<FieldSpec<S>>& fields, const std::string& name) {
  for (const FieldSpec<S>& f : fields) {
    if (name == f.name) return &f;
  }
  return nullptr;
}

}  // namespace deepig

// One table entry: the field `member` of struct S (a path such as hyper.gamma is allowed)
// under the Python name `name`.
#define DEEPIG_FIELD_AS(S, name, member, doc)                         \
  ::deepig::FieldSpec<S> {                                            \
    name, +[](S& s) -> decltype((s.member)) { return s.member; }, doc \
  }
#define DEEPIG_FIELD(S, member, doc) DEEPIG_FIELD_AS(S, #member, member, doc)

#endif  // DEEPIG_COMMON_FIELDS_H_
