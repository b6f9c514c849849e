// The terminal status block: its rows are kept out of the scroll region, it is redrawn in
// place (never below the last one), cut to the terminal's width and set again on a resize.
#include "mnode/status/status_screen.h"

#include <gtest/gtest.h>

namespace dslam::mnode {
namespace {

int Count(const std::string& s, const std::string& what) {
  int n = 0;
  for (size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
  return n;
}

TEST(StatusScreen, KeepsTheBlockBelowTheScrollRegionAndRedrawsItInPlace) {
  StatusScreen screen;
  const std::string first = screen.Draw("head\n  enode 1\n  enode 2\n", 45, 160);
  EXPECT_EQ(screen.block_rows(), 3);
  EXPECT_NE(first.find("\x1b[1;42r"), std::string::npos) << "log in rows 1..42";
  EXPECT_NE(first.find("\x1b[43;1H\x1b[2Khead"), std::string::npos);
  EXPECT_NE(first.find("\x1b[45;1H\x1b[2K  enode 2"), std::string::npos);
  EXPECT_EQ(first.substr(first.size() - 2),
            "\x1b"
            "8")
      << "the cursor goes back to the log";

  const std::string next = screen.Draw("head 2\n  enode 1\n  enode 2\n", 45, 160);
  EXPECT_EQ(next.find(";42r"), std::string::npos) << "no new region";
  EXPECT_EQ(Count(next, "\n"), 0) << "nothing scrolls";
  EXPECT_NE(next.find("\x1b[43;1H\x1b[2Khead 2"), std::string::npos);

  // A shorter block keeps its rows (blank), a longer one takes more.
  EXPECT_NE(screen.Draw("head\n", 45, 160)
                .find("\x1b[44;1H\x1b[2K\x1b[45;1H\x1b[2K\x1b"
                      "8"),
            std::string::npos);
  EXPECT_NE(screen.Draw("a\nb\nc\nd\n", 45, 160).find("\x1b[1;41r"), std::string::npos);
  EXPECT_EQ(screen.block_rows(), 4);
}

TEST(StatusScreen, FollowsTheTerminalsSizeAndCutsLongLines) {
  StatusScreen screen;
  screen.Draw("head\nnode\n", 45, 160);
  const std::string resized = screen.Draw(std::string(100, 'x') + "\nnode\n", 30, 40);
  EXPECT_NE(resized.find("\x1b[1;28r"), std::string::npos);
  EXPECT_NE(resized.find("\x1b[2J"), std::string::npos);
  EXPECT_NE(resized.find("\x1b[29;1H\x1b[2K" + std::string(39, 'x') + "\x1b[30;1H"),
            std::string::npos);
  EXPECT_EQ(screen.Finish(), "\x1b[r\x1b[30;1H\n");
  // A terminal smaller than the block keeps a few rows for the log.
  StatusScreen tiny;
  tiny.Draw("1\n2\n3\n4\n5\n6\n", 6, 80);
  EXPECT_EQ(tiny.block_rows(), 3);
}

}  // namespace
}  // namespace dslam::mnode
