// Roles, ordered: each includes the rights of those below it.
#pragma once

#include <optional>
#include <string_view>

namespace cranio::auth {

enum class Role : int { kViewer = 0, kPlanner = 1, kOperator = 2, kAdmin = 3 };

std::string_view role_name(Role role);
std::optional<Role> parse_role(std::string_view name);
inline bool role_at_least(Role have, Role need) {
  return static_cast<int>(have) >= static_cast<int>(need);
}

}  // namespace cranio::auth
