// JSON <-> Python for the binding files, and paths as Python gives them.
#include <cstdint>
#include <stdexcept>
#include <string>

#include "bindings.hpp"
#include "piezotune/error.hpp"

namespace piezotune::python {

py::object ToPython(const nlohmann::json& j) {
  using T = nlohmann::json::value_t;
  switch (j.type()) {
    case T::null:
      return py::none();
    case T::boolean:
      return py::bool_(j.get<bool>());
    case T::number_integer:
      return py::int_(j.get<std::int64_t>());
    case T::number_unsigned:
      return py::int_(j.get<std::uint64_t>());
    case T::number_float:
      return py::float_(j.get<double>());
    case T::string:
      return py::str(j.get_ref<const std::string&>());
    case T::array: {
      py::list list;
      for (const auto& e : j) list.append(ToPython(e));
      return list;
    }
    case T::object: {
      py::dict dict;
      for (const auto& [key, value] : j.items()) dict[py::str(key)] = ToPython(value);
      return dict;
    }
    default:
      throw std::logic_error("ToPython: a JSON value without a Python form");
  }
}

nlohmann::json FromPython(py::handle h, const std::string& file, const std::string& where) {
  if (h.is_none()) return nullptr;
  if (py::isinstance<py::bool_>(h)) return h.cast<bool>();
  if (py::isinstance<py::int_>(h)) {
    try {
      return h.cast<std::int64_t>();
    } catch (const py::cast_error&) {
      throw InputError(file, where, "integer out of the range of a 64-bit integer");
    }
  }
  if (py::isinstance<py::float_>(h)) return h.cast<double>();
  if (py::isinstance<py::str>(h)) return h.cast<std::string>();
  if (py::isinstance<py::dict>(h)) {
    nlohmann::json object = nlohmann::json::object();
    for (const auto& [key, value] : h.cast<py::dict>()) {
      if (!py::isinstance<py::str>(key))
        throw InputError(file, where.empty() ? "/" : where,
                         "keys must be strings, got " + std::string(py::repr(key)));
      const std::string name = key.cast<std::string>();
      object[name] = FromPython(value, file, where + "/" + name);
    }
    return object;
  }
  if (py::isinstance<py::list>(h) || py::isinstance<py::tuple>(h)) {
    nlohmann::json array = nlohmann::json::array();
    std::size_t i = 0;
    for (const auto& e : h) array.push_back(FromPython(e, file, where + "/" + std::to_string(i++)));
    return array;
  }
  if (py::hasattr(h, "tolist"))  // numpy arrays and scalars
    return FromPython(h.attr("tolist")(), file, where);
  throw InputError(
      file, where.empty() ? "/" : where,
      "a " + py::type::of(h).attr("__name__").cast<std::string>() + " has no JSON form");
}

std::string PathText(const py::object& path) {
  return py::str(py::module_::import("os").attr("fsdecode")(path));
}

}  // namespace piezotune::python
