// Who did what, when, with which outcome. Append-only.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "storage/database.h"

namespace cranio::storage {

struct AuditEntry {
  int64_t id = 0;
  std::string at;
  std::optional<int64_t> token_id;
  std::string actor;    // token name, or "system"
  std::string action;   // e.g. "token.create"
  std::string target;   // e.g. "token/3"
  std::string outcome;  // "ok" or "denied" or "error"
  std::string details;  // JSON object text
};

class AuditLog {
 public:
  explicit AuditLog(Database& db) : db_(db) {}

  AuditEntry append(std::optional<int64_t> token_id, const std::string& actor,
                    const std::string& action, const std::string& target,
                    const std::string& outcome, const std::string& details_json = "{}");
  // Newest first, entries with id < before_id when given.
  std::vector<AuditEntry> list(int limit, std::optional<int64_t> before_id = std::nullopt) const;

  // Called after every append (from the appending thread). Set once, before use.
  void set_observer(std::function<void(const AuditEntry&)> observer) {
    observer_ = std::move(observer);
  }

 private:
  Database& db_;
  std::function<void(const AuditEntry&)> observer_;
};

}  // namespace cranio::storage
