// CURVE key files, allow-lists and the bind rule (common/curve_keys.hpp), and the CLI options
// that use them (`gripfarm keygen`, --key/--allow/--insecure, --server-key).

#include <sys/stat.h>

#include <fstream>

#include <gtest/gtest.h>

#include "common/curve_keys.hpp"
#include "tests/farm/farm_harness.hpp"

namespace gripfarm::test {
namespace {

void write_text(const std::string& path, const std::string& text, mode_t mode = 0600) {
  std::ofstream(path) << text;
  ::chmod(path.c_str(), mode);
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const CurveKeyError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(CurveKeys, KeyFilesRoundTripWithAPrivateSecretFile) {
  ASSERT_TRUE(curve_available()) << "Debian 12's libzmq has CURVE";
  TempDir dir;
  const CurveKeyPair keys = generate_key_pair();
  ASSERT_TRUE(is_z85_key(keys.public_key));
  ASSERT_TRUE(is_z85_key(keys.secret_key));
  write_key_files(dir.path("w1"), keys);
  const CurveKeyPair read = read_secret_key_file(dir.path("w1.key"));
  EXPECT_EQ(read.public_key, keys.public_key);
  EXPECT_EQ(read.secret_key, keys.secret_key);
  EXPECT_EQ(read_public_key_file(dir.path("w1.pub")), keys.public_key);
  EXPECT_EQ(read_public_key_file(dir.path("w1.key")), keys.public_key) << "the .key has both";
  struct stat st {};
  ASSERT_EQ(::stat(dir.path("w1.key").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  std::ifstream pub(dir.path("w1.pub"));
  const std::string text((std::istreambuf_iterator<char>(pub)), {});
  EXPECT_EQ(text.find(keys.secret_key), std::string::npos) << "the .pub must not hold the secret";
  // Never overwritten: a second keygen with the same name is refused.
  EXPECT_NE(error_of([&] {
              write_key_files(dir.path("w1"), generate_key_pair());
            }).find("exists already"),
            std::string::npos);
}

TEST(CurveKeys, MalformedKeyFilesGiveClearErrors) {
  TempDir dir;
  const CurveKeyPair keys = generate_key_pair();
  const CurveKeyPair other = generate_key_pair();
  const auto zcert = [](const std::string& pub, const std::string& sec) {
    return "metadata\ncurve\n    public-key = \"" + pub + "\"\n    secret-key = \"" + sec + "\"\n";
  };
  write_text(dir.path("short.key"), zcert(keys.public_key, keys.secret_key.substr(0, 39)));
  EXPECT_NE(error_of([&] {
              read_secret_key_file(dir.path("short.key"));
            }).find("short.key:4: secret-key is 39 characters long"),
            std::string::npos);
  std::string bad = keys.secret_key;
  bad[5] = '~';  // not in the Z85 alphabet
  write_text(dir.path("bad.key"), zcert(keys.public_key, bad));
  EXPECT_NE(error_of([&] { read_secret_key_file(dir.path("bad.key")); }).find("not valid Z85"),
            std::string::npos);
  write_text(dir.path("mixed.key"), zcert(other.public_key, keys.secret_key));
  EXPECT_NE(error_of([&] {
              read_secret_key_file(dir.path("mixed.key"));
            }).find("public-key does not belong to secret-key"),
            std::string::npos);
  write_text(dir.path("only.pub"),
             "metadata\ncurve\n    public-key = \"" + keys.public_key + "\"\n");
  EXPECT_NE(error_of([&] { read_secret_key_file(dir.path("only.pub")); }).find("no secret-key"),
            std::string::npos);
  write_text(dir.path("open.key"), zcert(keys.public_key, keys.secret_key), 0640);
  EXPECT_NE(error_of([&] {
              read_secret_key_file(dir.path("open.key"));
            }).find("open to its group or others (mode 0640)"),
            std::string::npos);
  write_text(dir.path("closed.key"), zcert(keys.public_key, keys.secret_key), 0600);
  EXPECT_EQ(read_secret_key_file(dir.path("closed.key")).secret_key, keys.secret_key);
  EXPECT_NE(error_of([&] { read_public_key_file(dir.path("missing.pub")); })
                .find("cannot open the key file"),
            std::string::npos);
  write_text(dir.path("empty.pub"), "# nothing\n");
  EXPECT_NE(error_of([&] { read_public_key_file(dir.path("empty.pub")); }).find("no public-key"),
            std::string::npos);
  write_text(dir.path("bare.pub"), keys.public_key + "\n");  // a saved `gripfarm keygen` stdout
  EXPECT_EQ(read_public_key_file(dir.path("bare.pub")), keys.public_key);
}

TEST(CurveKeys, AllowListsTakeBareKeysNamesCommentsAndConcatenatedPubFiles) {
  TempDir dir;
  const CurveKeyPair a = generate_key_pair(), b = generate_key_pair(), c = generate_key_pair();
  write_key_files(dir.path("c"), c);
  std::ifstream pub(dir.path("c.pub"));
  const std::string c_pub((std::istreambuf_iterator<char>(pub)), {});
  write_text(dir.path("allow"),
             "# lab workers\n\n" + a.public_key + "  lab-pc-1\n" + b.public_key + "\n" + c_pub);
  EXPECT_EQ(read_allow_list(dir.path("allow")),
            (std::vector<std::string>{a.public_key, b.public_key, c.public_key}));
  write_text(dir.path("typo"), "# ok\n" + a.public_key + "\n" + "tooshort pc2\n");
  EXPECT_NE(error_of([&] {
              read_allow_list(dir.path("typo"));
            }).find("typo:3: expected a Z85 public key"),
            std::string::npos);
  write_text(dir.path("secret"), "    secret-key = \"" + a.secret_key + "\"\n");
  EXPECT_NE(error_of([&] { read_allow_list(dir.path("secret")); }).find("public keys only"),
            std::string::npos);
}

TEST(CurveKeys, OnlyLoopbackAndIpcEndpointsAreLocal) {
  for (const char* local :
       {"tcp://127.0.0.1:5555", "tcp://127.0.0.1:*", "tcp://127.255.255.254:1",
        "tcp://localhost:5555", "tcp://[::1]:5555", "ipc:///tmp/gf.sock", "inproc://x"}) {
    EXPECT_TRUE(is_loopback_endpoint(local)) << local;
  }
  for (const char* remote :
       {"tcp://*:5555", "tcp://0.0.0.0:5555", "tcp://128.0.0.1:5555", "tcp://126.255.255.255:5555",
        "tcp://10.213.0.1:5555", "tcp://eth0:5555", "tcp://[::]:5555", "tcp://127.0.0.1.evil:5",
        "tcp://127.0.0.256:5", "ws://127.0.0.1:5", "tcp://localhost.lan:1"}) {
    EXPECT_FALSE(is_loopback_endpoint(remote)) << remote;
  }
}

TEST(CurveKeys, ANonLoopbackBindNeedsKeysOrInsecure) {
  const std::string refused =
      error_of([] { (void)check_bind_security("tcp://*:5555", false, false); });
  EXPECT_NE(refused.find("gripfarm keygen"), std::string::npos) << refused;
  EXPECT_NE(refused.find("--insecure"), std::string::npos) << refused;
  EXPECT_NE(check_bind_security("tcp://*:5555", false, true).find("WARNING"), std::string::npos);
  EXPECT_EQ(check_bind_security("tcp://*:5555", true, false), "");
  EXPECT_EQ(check_bind_security("tcp://127.0.0.1:*", false, false), "");
  EXPECT_EQ(check_bind_security("ipc:///tmp/x", false, false), "");
}

TEST(CurveKeysCli, KeygenWritesAPairThatTheCoordinatorAndWorkerAccept) {
  TempDir dir;
  FarmProcess keygen({"keygen", "coord", "--out", dir.path()});
  ASSERT_EQ(keygen.wait_exit(20s), std::optional<int>(0)) << keygen.all_output();
  EXPECT_NO_THROW(read_secret_key_file(dir.path("coord.key")));
  FarmProcess again({"keygen", "coord", "--out", dir.path()});
  EXPECT_EQ(again.wait_exit(20s), std::optional<int>(2));
  EXPECT_GE(again.count_lines("exists already"), 1u) << again.all_output();
  FarmProcess slash({"keygen", "a/b", "--out", dir.path()});
  EXPECT_EQ(slash.wait_exit(20s), std::optional<int>(2));
}

TEST(CurveKeysCli, TheBindRuleAndTheKeyOptionsAreCheckedBeforeAnythingIsWritten) {
  TempDir dir;
  write_file(dir.path("s.json"),
             R"({"objective":"sphere","dimension":2,"ga":{"population_size":4,"generations":1}})");
  FarmProcess keygen({"keygen", "coord", "--out", dir.path()});
  ASSERT_EQ(keygen.wait_exit(20s), std::optional<int>(0));
  write_file(dir.path("allow"), "# none yet\n");
  const auto run = [&](std::vector<std::string> extra) {
    std::vector<std::string> args{"coordinator", "--scenario",  dir.path("s.json"),
                                  "--run-dir",   dir.path("r"), "--quiet"};
    args.insert(args.end(), extra.begin(), extra.end());
    auto p = std::make_unique<FarmProcess>(args);
    return p;
  };
  auto open = run({"--bind", "tcp://*:0"});
  EXPECT_EQ(open->wait_exit(20s), std::optional<int>(2));
  EXPECT_GE(open->count_lines("gripfarm keygen"), 1u) << open->all_output();
  EXPECT_FALSE(std::filesystem::exists(dir.path("r"))) << "refused before the run dir is made";
  auto any = run({"--bind", "tcp://0.0.0.0:0"});
  EXPECT_EQ(any->wait_exit(20s), std::optional<int>(2));
  auto no_allow = run({"--bind", "tcp://*:0", "--key", dir.path("coord.key")});
  EXPECT_EQ(no_allow->wait_exit(20s), std::optional<int>(2));
  EXPECT_GE(no_allow->count_lines("--key needs --allow"), 1u) << no_allow->all_output();
  // --insecure: accepted, loudly. The run is tiny and ends by itself... with no worker it would
  // not, so it is stopped once it listens.
  auto insecure = run({"--bind", "tcp://*:0", "--insecure"});
  EXPECT_TRUE(insecure->wait_for_line("WARNING: --insecure", 20s)) << insecure->all_output();
  EXPECT_TRUE(insecure->wait_for_line("listening on", 20s)) << insecure->all_output();
  insecure.reset();
  std::filesystem::remove_all(dir.path("r"));
  auto keyed =
      run({"--bind", "tcp://*:0", "--key", dir.path("coord.key"), "--allow", dir.path("allow")});
  EXPECT_TRUE(keyed->wait_for_line("listening on", 20s)) << keyed->all_output();
  EXPECT_EQ(keyed->count_lines("WARNING"), 0u);
  keyed.reset();
  std::filesystem::remove_all(dir.path("r"));
  FarmProcess worker({"worker", "--connect", "tcp://127.0.0.1:1", "--key", dir.path("coord.key")});
  EXPECT_EQ(worker.wait_exit(20s), std::optional<int>(2));
  EXPECT_GE(worker.count_lines("--key needs --server-key"), 1u) << worker.all_output();
}

TEST(CurveKeysCli, ALocalRunNeedsNoKeysAndAKeyedOneServesItsLocalWorkers) {
  TempDir dir;
  write_file(
      dir.path("s.json"),
      R"({"objective":"sphere","dimension":2,"seed":3,"ga":{"population_size":6,"generations":3}})");
  FarmProcess plain({"run", "--scenario", dir.path("s.json"), "--workers", "1", "--run-dir",
                     dir.path("plain"), "--quiet"});
  ASSERT_EQ(plain.wait_exit(60s), std::optional<int>(0)) << plain.all_output();
  FarmProcess ipc({"run", "--scenario", dir.path("s.json"), "--workers", "1", "--run-dir",
                   dir.path("ipc"), "--bind", "ipc://" + dir.path("sock"), "--quiet"});
  ASSERT_EQ(ipc.wait_exit(60s), std::optional<int>(0)) << ipc.all_output();
  FarmProcess keygen({"keygen", "coord", "--out", dir.path()});
  ASSERT_EQ(keygen.wait_exit(20s), std::optional<int>(0));
  write_file(dir.path("allow"), "# only the coordinator's own local workers\n");
  FarmProcess keyed({"run", "--scenario", dir.path("s.json"), "--workers", "1", "--run-dir",
                     dir.path("keyed"), "--bind", "tcp://*:0", "--key", dir.path("coord.key"),
                     "--allow", dir.path("allow"), "--quiet"});
  ASSERT_EQ(keyed.wait_exit(60s), std::optional<int>(0)) << keyed.all_output();
  const auto best = [&](const std::string& run) {
    return read_json(dir.path(run + "/result.json")).at("best_genes");
  };
  EXPECT_EQ(best("ipc"), best("plain"));
  EXPECT_EQ(best("keyed"), best("plain"));
}

}  // namespace
}  // namespace gripfarm::test
