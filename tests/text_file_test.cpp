#include "../src/text_file.hpp"

#include "test_support.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace wingflock::detail {
namespace {

namespace fs = std::filesystem;

class TextFileTest : public ::testing::Test {
 protected:
  test::TempDir tmp_;
  const fs::path& dir_ = tmp_.path();
};

TEST_F(TextFileTest, AppearsUnderItsNameOnlyWhenClosed) {
  TextFile f(dir_ / "a.csv");
  f.buffer().append(std::string_view("x,y\n"));
  f.flush();
  EXPECT_FALSE(fs::exists(dir_ / "a.csv"));
  EXPECT_TRUE(fs::exists(dir_ / "a.csv.partial"));
  f.close();
  EXPECT_TRUE(fs::exists(dir_ / "a.csv"));
  EXPECT_FALSE(fs::exists(dir_ / "a.csv.partial"));
  std::ifstream in(dir_ / "a.csv");
  std::stringstream s;
  s << in.rdbuf();
  EXPECT_EQ(s.str(), "x,y\n");
}

TEST_F(TextFileTest, AbandonedFileStaysPartial) {
  {
    TextFile f(dir_ / "b.csv");
    f.buffer().append(std::string_view("1\n"));
  }  // destroyed without close(), as when a run throws
  EXPECT_FALSE(fs::exists(dir_ / "b.csv"));
  EXPECT_TRUE(fs::exists(dir_ / "b.csv.partial"));
}

TEST_F(TextFileTest, FullDiskIsAnErrorNamingTheFile) {
  // The partial file is a link to /dev/full, where every write fails with ENOSPC.
  fs::create_symlink("/dev/full", dir_ / "c.csv.partial");
  TextFile f(dir_ / "c.csv");
  f.buffer().append(std::string(1000, 'x'));
  try {
    f.close();
    FAIL() << "no error on a full disk";
  } catch (const WriteError& e) {
    EXPECT_NE(std::string(e.what()).find("c.csv: write failed (is the disk full?)"),
              std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(dir_ / "c.csv"));
}

TEST_F(TextFileTest, UncreatableFileIsAnError) {
  std::ofstream(dir_ / "plain") << "a regular file";
  try {
    TextFile f(dir_ / "plain" / "d.csv");
    FAIL();
  } catch (const WriteError& e) {
    EXPECT_NE(std::string(e.what()).find("d.csv: cannot create the file"), std::string::npos);
  }
}

}  // namespace
}  // namespace wingflock::detail
