#include <gtest/gtest.h>

#include <atomic>
#include <fstream>
#include <thread>

#include "auth/token_store.h"
#include "storage/audit_log.h"
#include "storage/blob_store.h"
#include "storage/database.h"
#include "test_database.h"
#include "test_dir.h"
#include "util/hash.h"

namespace cranio::storage {
namespace {

std::string pragma(Database& db, const std::string& name) {
  return db.with([&](Database& d) {
    auto s = d.prepare("PRAGMA " + name);
    return s.step() ? s.column_text(0) : std::string();
  });
}

TEST(Database, MigratesToTheNewestSchemaWithWalAndForeignKeys) {
  if (testing::testing_postgres()) GTEST_SKIP() << "SQLite's journal and pragmas";
  testing::TempDir dir;
  auto db_owner = Database::open(testing::test_database(dir.path(), "cranio.db"));
  Database& db = *db_owner;
  EXPECT_EQ(db.schema_version(), migrations().back().version);
  EXPECT_EQ(pragma(db, "journal_mode"), "wal");
  EXPECT_EQ(pragma(db, "foreign_keys"), "1");
  EXPECT_TRUE(db.healthy());
}

TEST(Database, ForeignKeysAreEnforced) {
  testing::TempDir dir;
  auto db_owner = Database::open(testing::test_database(dir.path(), "cranio.db"));
  Database& db = *db_owner;
  EXPECT_THROW(db.with([](Database& d) {
    d.exec(
        "INSERT INTO audit(at, token_id, actor, action, outcome) VALUES('t', 999, 'a', 'b', 'ok')");
  }),
               StorageError);
}

TEST(Database, ReopeningKeepsDataAndDoesNotReapplyMigrations) {
  testing::TempDir dir;
  {
    auto db_owner = Database::open(testing::test_database(dir.path(), "cranio.db"));
    Database& db = *db_owner;
    auth::TokenStore(db).create("keeper", auth::Role::kPlanner, std::nullopt);
  }
  auto db_owner = Database::open(testing::test_database(dir.path(), "cranio.db"));
  Database& db = *db_owner;
  auto tokens = auth::TokenStore(db).list();
  ASSERT_EQ(tokens.size(), 1u);
  EXPECT_EQ(tokens[0].name, "keeper");
  const int rows = db.with([](Database& d) {
    auto s = d.prepare("SELECT COUNT(*) FROM schema_migrations");
    s.step();
    return static_cast<int>(s.column_int64(0));
  });
  EXPECT_EQ(rows, static_cast<int>(migrations().size()));
}

TEST(Database, RefusesASchemaNewerThanTheBuild) {
  testing::TempDir dir;
  {
    auto db_owner = Database::open(testing::test_database(dir.path(), "cranio.db"));
    Database& db = *db_owner;
    db.with([](Database& d) {
      d.exec("INSERT INTO schema_migrations VALUES(9999, 'from the future', 'now')");
    });
  }
  EXPECT_THROW(Database::open(testing::test_database(dir.path(), "cranio.db")), StorageError);
}

TEST(Database, TransactionRollsBackWhenTheBodyThrows) {
  testing::TempDir dir;
  auto db_owner = Database::open(testing::test_database(dir.path(), "cranio.db"));
  Database& db = *db_owner;
  EXPECT_THROW(db.transaction([](Database& d) {
    d.exec("INSERT INTO blobs VALUES('" + std::string(64, 'a') + "', 1, 'x', 'now', NULL)");
    throw std::runtime_error("boom");
  }),
               std::runtime_error);
  const int64_t n = db.with([](Database& d) {
    auto s = d.prepare("SELECT COUNT(*) FROM blobs");
    s.step();
    return s.column_int64(0);
  });
  EXPECT_EQ(n, 0);
}

TEST(BlobStore, StoresByContentHashOnceAndReadsBack) {
  testing::TempDir dir;
  BlobStore blobs(dir.path() / "blobs");
  const auto a = blobs.put("skull bytes");
  EXPECT_TRUE(a.created);
  EXPECT_EQ(a.hash, sha256_hex("skull bytes"));
  EXPECT_EQ(a.size_bytes, 11u);
  const auto again = blobs.put("skull bytes");
  EXPECT_FALSE(again.created);
  EXPECT_EQ(blobs.read(a.hash), "skull bytes");
  EXPECT_TRUE(blobs.contains(a.hash));
  EXPECT_FALSE(blobs.contains(sha256_hex("other")));
  EXPECT_FALSE(blobs.contains("../../etc/passwd"));
  EXPECT_THROW(blobs.read(sha256_hex("other")), StorageError);
}

TEST(BlobStore, KnownSha256Vector) {
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(BlobStore, RemovesLeftoversOfInterruptedWrites) {
  testing::TempDir dir;
  { BlobStore blobs(dir.path() / "blobs"); }
  const auto tmp = dir.path() / "blobs" / "tmp";
  std::ofstream(tmp / "half-written") << "partial";
  std::filesystem::last_write_time(
      tmp / "half-written", std::filesystem::file_time_type::clock::now() - std::chrono::hours(2));
  // Another craniod of a fleet sharing the folder is writing this one now: it stays.
  std::ofstream(tmp / "being-written") << "in progress";
  BlobStore blobs(dir.path() / "blobs");
  EXPECT_FALSE(std::filesystem::exists(tmp / "half-written"));
  EXPECT_TRUE(std::filesystem::exists(tmp / "being-written"));
}

TEST(TokenStore, StoresOnlyAHashAndAuthenticatesTheSecret) {
  testing::TempDir dir;
  auto db_owner = Database::open(testing::test_database(dir.path(), "cranio.db"));
  Database& db = *db_owner;
  auth::TokenStore tokens(db);
  auto t = tokens.create("surgeon", auth::Role::kOperator, std::nullopt);
  EXPECT_EQ(t.secret.rfind("cranio_", 0), 0u);
  const int64_t plain = db.with([&](Database& d) {
    auto s = d.prepare("SELECT COUNT(*) FROM tokens WHERE secret_hash = ? OR prefix = ?");
    s.bind(1, t.secret).bind(2, t.secret);
    s.step();
    return s.column_int64(0);
  });
  EXPECT_EQ(plain, 0) << "the secret itself must never be stored";
  auto who = tokens.authenticate(t.secret);
  ASSERT_TRUE(who);
  EXPECT_EQ(who->role, auth::Role::kOperator);
  EXPECT_FALSE(tokens.authenticate(t.secret + "x"));
  EXPECT_FALSE(tokens.authenticate("not-a-token"));
  EXPECT_EQ(tokens.revoke(t.info.id), auth::TokenStore::Revoked::kYes);
  EXPECT_EQ(tokens.revoke(t.info.id), auth::TokenStore::Revoked::kWasNotActive);
  EXPECT_FALSE(tokens.authenticate(t.secret));
}

TEST(Tokens, TheLastActiveAdminIsNeverRevokedEvenByTwoAdminsAtOnce) {
  testing::TempDir dir;
  auto db_owner = Database::open(testing::test_database(dir.path(), "t.db"));
  Database& db = *db_owner;
  auth::TokenStore tokens(db);
  const auto a = tokens.create("a", auth::Role::kAdmin, std::nullopt);
  const auto b = tokens.create("b", auth::Role::kAdmin, std::nullopt);
  // Each revokes the other at the same moment: the check and the revoke are one statement.
  std::atomic<int> revoked{0};
  std::thread ta([&] { revoked += tokens.revoke(b.info.id) == auth::TokenStore::Revoked::kYes; });
  std::thread tb([&] { revoked += tokens.revoke(a.info.id) == auth::TokenStore::Revoked::kYes; });
  ta.join();
  tb.join();
  EXPECT_EQ(revoked.load(), 1);
  EXPECT_EQ(tokens.count_active_admins(), 1);
  const auto left = tokens.authenticate(a.secret) ? a.info.id : b.info.id;
  EXPECT_EQ(tokens.revoke(left), auth::TokenStore::Revoked::kLastAdmin);
}

TEST(Roles, AreOrdered) {
  using auth::Role;
  EXPECT_TRUE(auth::role_at_least(Role::kAdmin, Role::kOperator));
  EXPECT_TRUE(auth::role_at_least(Role::kPlanner, Role::kPlanner));
  EXPECT_FALSE(auth::role_at_least(Role::kViewer, Role::kPlanner));
  EXPECT_EQ(auth::parse_role("operator"), Role::kOperator);
  EXPECT_FALSE(auth::parse_role("root"));
}

TEST(AuditLog, AppendsAndListsNewestFirstWithPaging) {
  testing::TempDir dir;
  auto db_owner = Database::open(testing::test_database(dir.path(), "cranio.db"));
  Database& db = *db_owner;
  AuditLog audit(db);
  int observed = 0;
  audit.set_observer([&](const AuditEntry&) { ++observed; });
  for (int i = 0; i < 5; ++i)
    audit.append(std::nullopt, "system", "test." + std::to_string(i), "", "ok");
  EXPECT_EQ(observed, 5);
  auto page = audit.list(2);
  ASSERT_EQ(page.size(), 2u);
  EXPECT_EQ(page[0].action, "test.4");
  auto next = audit.list(10, page[1].id);
  ASSERT_EQ(next.size(), 3u);
  EXPECT_EQ(next[0].action, "test.2");
}

}  // namespace
}  // namespace cranio::storage

namespace cranio::storage {
namespace {

TEST(Database, LocationsShowNoPassword) {
  EXPECT_EQ(redact_url("postgresql://cranio:s3cret@db.or:5432/cranio"),
            "postgresql://cranio:***@db.or:5432/cranio");
  EXPECT_EQ(redact_url("postgresql://cranio@db/cranio?sslmode=require&password=s3cret&x=1"),
            "postgresql://cranio@db/cranio?sslmode=require&password=***&x=1");
  EXPECT_EQ(redact_url("postgresql://db/cranio?password=s3cret"),
            "postgresql://db/cranio?password=***");
  EXPECT_EQ(redact_url("/var/lib/cranio/cranio.db"), "/var/lib/cranio/cranio.db");
  EXPECT_TRUE(is_postgres_url("postgres://x/y"));
  EXPECT_FALSE(is_postgres_url("data/postgresql://x"));
}

}  // namespace
}  // namespace cranio::storage
