// Every small file GripFarm reads whole has a size cap (docs/scenario.md): a file at the cap is
// read, one byte more is refused naming the file and the limit, and /dev/zero is refused at once
// instead of being read until memory runs out. Key files and allow-lists, status.json.

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "common/json_limits.hpp"

namespace {

struct Outcome {
  int exit_code{-1};
  std::string err;
};

/// `gripfarm ARGS` with its stderr.
Outcome gripfarm(const std::string& args) {
  const std::string err_path =
      ::testing::TempDir() + "/gripfarm_file_limits_" + std::to_string(getpid()) + ".txt";
  const int status = std::system(
      (std::string(GRIPFARM_BINARY) + " " + args + " >/dev/null 2>" + err_path).c_str());
  Outcome o;
  o.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream err(err_path);
  o.err.assign(std::istreambuf_iterator<char>(err), std::istreambuf_iterator<char>());
  std::remove(err_path.c_str());
  return o;
}

std::string temp_dir(const char* name) {
  const std::string dir = ::testing::TempDir() + "/" + name + "_" + std::to_string(getpid());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

TEST(ReadCappedFile, ReadsAFileAtTheCapAndRefusesOneByteMoreNamingFileAndLimit) {
  const std::string dir = temp_dir("read_capped");
  std::ofstream(dir + "/at") << std::string(100, 'x');
  std::ofstream(dir + "/over") << std::string(101, 'x');
  EXPECT_EQ(gripfarm::read_capped_file(dir + "/at", 100, "the test file").size(), 100u);
  try {
    (void)gripfarm::read_capped_file(dir + "/over", 100, "the test file");
    ADD_FAILURE() << "a file over the cap was read";
  } catch (const gripfarm::FileLimitError& e) {
    EXPECT_EQ(std::string(e.what()),
              dir + "/over: larger than the 100 bytes allowed for the test file");
  }
  try {
    (void)gripfarm::read_capped_file(dir + "/missing", 100, "the test file");
    ADD_FAILURE() << "a missing file was read";
  } catch (const gripfarm::FileLimitError& e) {
    EXPECT_NE(std::string(e.what()).find(dir + "/missing: cannot open the test file ("),
              std::string::npos)
        << e.what();
  }
  // /dev/zero has no end: refused after cap + 1 bytes.
  EXPECT_THROW((void)gripfarm::read_capped_file("/dev/zero", gripfarm::kMaxSmallFileBytes, "x"),
               gripfarm::FileLimitError);
  std::filesystem::remove_all(dir);
}

TEST(FileLimits, AnAllowListOrKeyFileThatIsDevZeroIsRefusedNamingItAndTheLimit) {
  const std::string dir = temp_dir("file_limits_keys");
  ASSERT_EQ(gripfarm("keygen coord --out " + dir).exit_code, 0);
  const std::string limit = std::to_string(gripfarm::kMaxSmallFileBytes);
  std::string scenario = GRIPFARM_SOURCE_DIR;
  scenario.append("/scenarios/sphere.json");
  const Outcome allow =
      gripfarm("coordinator --scenario " + scenario + " --bind tcp://127.0.0.1:0 --run-dir " + dir +
               "/run --key " + dir + "/coord.key --allow /dev/zero");
  EXPECT_EQ(allow.exit_code, 2) << allow.err;
  EXPECT_NE(allow.err.find("/dev/zero: larger than the " + limit +
                           " bytes allowed for the "
                           "allow-list"),
            std::string::npos)
      << allow.err;
  const Outcome key = gripfarm("worker --connect tcp://127.0.0.1:1 --key /dev/zero --server-key " +
                               dir + "/coord.pub");
  EXPECT_EQ(key.exit_code, 2) << key.err;
  EXPECT_NE(key.err.find("/dev/zero: larger than the " + limit + " bytes allowed for the key file"),
            std::string::npos)
      << key.err;
  std::filesystem::remove_all(dir);
}

TEST(FileLimits, AStatusDocumentThatIsDevZeroIsRefusedNamingItAndTheLimit) {
  const std::string dir = temp_dir("file_limits_status");
  std::filesystem::create_symlink("/dev/zero", dir + "/status.json");
  const Outcome status = gripfarm("status " + dir);
  EXPECT_EQ(status.exit_code, 2) << status.err;
  EXPECT_NE(status.err.find(dir + "/status.json: larger than the " +
                            std::to_string(gripfarm::kMaxSmallFileBytes) +
                            " bytes allowed for a status document"),
            std::string::npos)
      << status.err;
  std::filesystem::remove_all(dir);
}

}  // namespace
