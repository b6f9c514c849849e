// A standalone enode (no --node-id) is node 0: its --dump-keyframes files hold keyframes of
// node 0, and dslam-inspect shows them like any other (the wire's "0 = unset" rule is for
// network messages, not for a node's own diagnostic files). Ids are kept exactly, sub-maps
// included.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

#include "common/wire/keyframe_file.h"
#include "support/output_files.h"
#include "support/plane_keyframe.h"
#include "support/test_dir.h"

namespace dslam::tools {
namespace {

namespace fs = std::filesystem;

fs::path Dir() { return dslam::testing::TestDir("standalone_dump"); }

TEST(StandaloneDump, KeyframesOfNodeZeroAreReadAndInspected) {
  for (const common::KeyframeId id : {common::KeyframeId{0, 7}, common::KeyframeId{2u << 16, 3}}) {
    const common::Keyframe kf =
        dslam::testing::PlaneKeyframe(id, common::Sim3d(), 2.5, /*with_image=*/true);
    const std::string file = (Dir() / common::KeyframeFileName(id)).string();
    ASSERT_TRUE(common::WriteKeyframeFile(kf, file).ok());
    auto read = common::ReadKeyframeFile(file);
    ASSERT_TRUE(read.ok()) << read.message();
    EXPECT_EQ(read->id, id);
    EXPECT_EQ(read->timestamp_s, kf.timestamp_s);
    EXPECT_EQ(cv::countNonZero(read->inv_depth > 0), cv::countNonZero(kf.inv_depth > 0));

    const std::string png = (Dir() / (id.ToString() + ".png")).string();
    const std::string log = (Dir() / "inspect.err").string();
    const std::string cmd = std::string(DSLAM_BINARY_DIR) + "/bin/dslam-inspect --keyframe " +
                            file + " --out " + png + " > /dev/null 2> " + log;
    const int rc = std::system(cmd.c_str());
    const std::string err = dslam::testing::ReadText(log);
    EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 0) << err;
    EXPECT_TRUE(fs::exists(png));
  }
}

}  // namespace
}  // namespace dslam::tools
