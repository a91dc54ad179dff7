// `--version` on the top level and on every subcommand: exit 0, the version, the git commit of
// the checkout it was built from ("unknown" outside one), the build type and the physics id.
// The generator script itself: "unknown" without .git, a physics id that follows the sources.

#include <gtest/gtest.h>

#include "membership_support.hpp"

namespace gripfarm::test {
namespace {

std::string git_head() {
  const std::string command =
      std::string("git -C '") + GRIPFARM_SOURCE_DIR + "' rev-parse HEAD 2>/dev/null";
  std::FILE* p = ::popen(command.c_str(), "r");
  if (p == nullptr) return "";
  char buf[128] = {};
  const std::size_t n = std::fread(buf, 1, sizeof buf - 1, p);
  ::pclose(p);
  std::string out(buf, n);
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out;
}

TEST(Version, EverySubcommandPrintsTheBuildAndExitsZero) {
  const std::regex format(
      R"(^gripfarm \d+\.\d+\.\d+ \(commit ([0-9a-f]{40}(-dirty)?|unknown), \w+ build, physics [0-9a-f]{16}\)\n$)");
  const std::string head = git_head();
  for (const std::vector<std::string>& args :
       std::vector<std::vector<std::string>>{{"--version"},
                                             {"eval", "--version"},
                                             {"run", "--version"},
                                             {"coordinator", "--version"},
                                             {"worker", "--version"},
                                             {"status", "--version"}}) {
    const auto v = run_gripfarm(args);
    EXPECT_EQ(v.exit_code, 0) << args[0];
    EXPECT_TRUE(std::regex_match(v.out, format)) << args[0] << ": " << v.out;
    if (std::filesystem::exists(std::string(GRIPFARM_SOURCE_DIR) + "/.git") && !head.empty()) {
      EXPECT_NE(v.out.find("commit " + head), std::string::npos)
          << args[0] << ": " << v.out << " (checkout at " << head
          << "; a commit since the last build?)";
    }
  }
}

struct Generated {
  std::string commit, physics;
};

Generated generate(const TempDir& tree, const std::string& files) {
  const std::string out = tree.path("out.hpp");
  const std::string command = std::string("'") + GRIPFARM_CMAKE_COMMAND +
                              "' -DSOURCE_DIR=" + tree.path() + " -DOUTPUT=" + out +
                              " -DVERSION=9.9.9 -DBUILD_TYPE=Test '-DTOOLCHAIN=gcc 1' "
                              "'-DPHYSICS_FILES=" +
                              files + "' -P " + GRIPFARM_SOURCE_DIR + "/cmake/build_info.cmake";
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
  const std::string text = read_file(out);
  auto value = [&](const std::string& name) {
    const std::regex re("#define " + name + " \"([^\"]*)\"");
    std::smatch m;
    return std::regex_search(text, m, re) ? m[1].str() : std::string("?");
  };
  return {value("GRIPFARM_BUILD_COMMIT"), value("GRIPFARM_BUILD_PHYSICS")};
}

TEST(Version, OutsideACheckoutTheCommitIsUnknownAndThePhysicsIdFollowsTheSources) {
  TempDir tree;  // like an unpacked tarball: sources, no .git
  write_file(tree.path("a.cpp"), "double f() { return 1.0; }\n");
  write_file(tree.path("b.hpp"), "#pragma once\n");
  const std::string files = tree.path("a.cpp") + "|" + tree.path("b.hpp");
  const Generated first = generate(tree, files);
  EXPECT_EQ(first.commit, "unknown");
  EXPECT_TRUE(std::regex_match(first.physics, std::regex("[0-9a-f]{16}"))) << first.physics;
  EXPECT_EQ(generate(tree, tree.path("b.hpp") + "|" + tree.path("a.cpp")).physics, first.physics)
      << "the order the files are listed in does not matter";
  write_file(tree.path("a.cpp"), "double f() { return 1.0000001; }\n");
  const Generated changed = generate(tree, files);
  EXPECT_NE(changed.physics, first.physics) << "a changed simulation source changes the id";
  write_file(tree.path("a.cpp"), "double f() { return 1.0; }\n");
  EXPECT_EQ(generate(tree, files).physics, first.physics);
}

}  // namespace
}  // namespace gripfarm::test
