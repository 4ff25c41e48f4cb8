#include "auth/roles.h"

namespace cranio::auth {

std::string_view role_name(Role role) {
  switch (role) {
    case Role::kViewer:
      return "viewer";
    case Role::kPlanner:
      return "planner";
    case Role::kOperator:
      return "operator";
    case Role::kAdmin:
      return "admin";
  }
  return "viewer";
}

std::optional<Role> parse_role(std::string_view name) {
  for (Role r : {Role::kViewer, Role::kPlanner, Role::kOperator, Role::kAdmin})
    if (role_name(r) == name) return r;
  return std::nullopt;
}

}  // namespace cranio::auth
