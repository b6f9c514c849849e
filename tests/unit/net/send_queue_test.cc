#include <gtest/gtest.h>

#include "common/net/fragment_assembler.h"
#include "common/net/send_queue.h"

namespace dslam::common {
namespace {

OutgoingMessage Msg(const std::string& body, Priority p, uint64_t key = 0) {
  return {body, p, 0, "test", key};
}

TEST(SendQueue, ControlAndBulkAreSeparateFifos) {
  SendQueue q;
  ASSERT_EQ(q.Push(Msg("b1", Priority::kBulk)), SendQueue::PushResult::kQueued);
  ASSERT_EQ(q.Push(Msg("c1", Priority::kControl)), SendQueue::PushResult::kQueued);
  ASSERT_EQ(q.Push(Msg("b2", Priority::kBulk)), SendQueue::PushResult::kQueued);
  ASSERT_EQ(q.Push(Msg("c2", Priority::kControl)), SendQueue::PushResult::kQueued);
  EXPECT_EQ(q.PopControl()->envelope, "c1");
  EXPECT_EQ(q.PopControl()->envelope, "c2");
  EXPECT_FALSE(q.PopControl());
  EXPECT_EQ(q.PopBulk()->envelope, "b1");
  EXPECT_EQ(q.PopBulk()->envelope, "b2");
  EXPECT_FALSE(q.PopBulk());
}

TEST(SendQueue, BulkIsBoundedByCountAndBytesControlIsNot) {
  SendQueueOptions options;
  options.max_bulk_messages = 2;
  options.max_bulk_bytes = 10;
  SendQueue q(options);
  EXPECT_EQ(q.Push(Msg("12345", Priority::kBulk)), SendQueue::PushResult::kQueued);
  EXPECT_EQ(q.Push(Msg("123456", Priority::kBulk)), SendQueue::PushResult::kFull);  // bytes
  EXPECT_EQ(q.Push(Msg("1234", Priority::kBulk)), SendQueue::PushResult::kQueued);
  EXPECT_EQ(q.Push(Msg("1", Priority::kBulk)), SendQueue::PushResult::kFull);  // count
  for (int i = 0; i < 1000; ++i)
    ASSERT_EQ(q.Push(Msg("cmd", Priority::kControl)), SendQueue::PushResult::kQueued);
  EXPECT_EQ(q.bulk_bytes(), 9u);
}

TEST(SendQueue, CoalescingReplacesTheQueuedMessage) {
  SendQueue q;
  ASSERT_EQ(q.Push(Msg("graph-1", Priority::kBulk, 7)), SendQueue::PushResult::kQueued);
  ASSERT_EQ(q.Push(Msg("kf", Priority::kBulk)), SendQueue::PushResult::kQueued);
  EXPECT_EQ(q.Push(Msg("graph-2", Priority::kBulk, 7)), SendQueue::PushResult::kReplaced);
  EXPECT_EQ(q.bulk_size(), 2u);
  EXPECT_EQ(q.PopBulk()->envelope, "graph-2");  // keeps its place in the queue
  EXPECT_EQ(q.PopBulk()->envelope, "kf");
}

TEST(SendQueue, ClosedRefuses) {
  SendQueue q;
  q.Push(Msg("x", Priority::kControl));
  q.Close();
  EXPECT_EQ(q.Push(Msg("y", Priority::kControl)), SendQueue::PushResult::kClosed);
  EXPECT_FALSE(q.PopControl());
}

TEST(FragmentAssembler, SplitAndReassemble) {
  std::string message(1000, '\0');
  for (size_t i = 0; i < message.size(); ++i) message[i] = static_cast<char>(i * 7);
  auto parts = SplitIntoFragments(message, 42, 300);
  ASSERT_EQ(parts.size(), 4u);
  FragmentAssembler assembler(2000);
  for (size_t i = 0; i < parts.size(); ++i) {
    auto r = assembler.Add(parts[i]);
    ASSERT_TRUE(r.ok()) << r.message();
    EXPECT_EQ(r->has_value(), i + 1 == parts.size());
    if (r->has_value()) {
      EXPECT_EQ(**r, message);
    }
  }
  EXPECT_FALSE(assembler.in_progress());
}

TEST(FragmentAssembler, RejectsGapsOtherMessagesAndOversize) {
  auto parts = SplitIntoFragments(std::string(1000, 'a'), 1, 300);
  FragmentAssembler a(2000);
  ASSERT_TRUE(a.Add(parts[0]).ok());
  EXPECT_FALSE(a.Add(parts[2]).ok());  // gap
  FragmentAssembler b(2000);
  ASSERT_TRUE(b.Add(parts[0]).ok());
  auto other = SplitIntoFragments(std::string(1000, 'b'), 2, 300);
  EXPECT_FALSE(b.Add(other[1]).ok());  // another message
  FragmentAssembler c(2000);
  EXPECT_FALSE(c.Add(parts[1]).ok());  // does not start at 0
  FragmentAssembler small(999);
  EXPECT_FALSE(small.Add(parts[0]).ok());  // announced total too large
}

}  // namespace
}  // namespace dslam::common
