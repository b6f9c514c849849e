#include <thread>

#include <gtest/gtest.h>

#include "common/concurrency/bounded_queue.h"
#include "common/core/flags.h"
#include "common/core/status.h"

namespace dslam::common {
namespace {

TEST(Status, CarriesMessageAndContext) {
  const Status s = Status::Error("bad").WithContext("file.txt");
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.message(), "file.txt: bad");
  EXPECT_TRUE(Status::Ok().WithContext("x").ok());
  Result<int> r = 4;
  EXPECT_EQ(*r, 4);
  Result<int> e = Status::Error("no");
  EXPECT_FALSE(e.ok());
  EXPECT_EQ(e.message(), "no");
}

TEST(FlagParser, RepeatedFlagCollectsEveryValue) {
  std::vector<std::string> agents;
  FlagParser p("prog", "test");
  p.AddRepeated("agent", &agents, "an agent");
  ASSERT_TRUE(p.Parse({"--agent", "a:euroc", "--agent=b"}).ok());
  EXPECT_EQ(agents, (std::vector<std::string>{"a:euroc", "b"}));
  EXPECT_FALSE(p.Parse({"--agent"}).ok());  // a value is needed
}

TEST(FlagParser, ParsesValuesSwitchesAndErrors) {
  std::string name = "x";
  int n = 1;
  double d = 0.5;
  bool sw = false;
  FlagParser p("prog", "test");
  p.Add("name", &name, "a name");
  p.Add("n", &n, "a count");
  p.Add("d", &d, "a number");
  p.AddSwitch("sw", &sw, "a switch");
  ASSERT_TRUE(p.Parse({"--name", "abc", "--n=7", "--d", "2.5", "--sw", "pos"}).ok());
  EXPECT_EQ(name, "abc");
  EXPECT_EQ(n, 7);
  EXPECT_DOUBLE_EQ(d, 2.5);
  EXPECT_TRUE(sw);
  EXPECT_TRUE(p.WasSet("n"));
  ASSERT_EQ(p.positional().size(), 1u);
  EXPECT_NE(p.Help().find("--name"), std::string::npos);

  FlagParser q("prog", "test");
  q.Add("n", &n, "a count");
  EXPECT_FALSE(q.Parse({"--unknown"}).ok());
  FlagParser r("prog", "test");
  r.Add("n", &n, "a count");
  EXPECT_FALSE(r.Parse({"--n", "seven"}).ok());
  FlagParser s("prog", "test");
  s.Add("n", &n, "a count");
  EXPECT_FALSE(s.Parse({"--n"}).ok());
}

TEST(BoundedQueue, BlocksWhenFullAndDrainsAfterClose) {
  BoundedQueue<int> q(2);
  EXPECT_TRUE(q.TryPush(1));
  EXPECT_TRUE(q.TryPush(2));
  EXPECT_FALSE(q.TryPush(3));
  std::thread producer([&] { EXPECT_TRUE(q.Push(3)); });  // blocks until a Pop
  EXPECT_EQ(*q.Pop(), 1);
  producer.join();
  q.Close();
  EXPECT_FALSE(q.Push(4));
  EXPECT_EQ(*q.Pop(), 2);
  EXPECT_EQ(*q.Pop(), 3);
  EXPECT_FALSE(q.Pop().has_value());
}

TEST(BoundedQueue, ManyProducersDeliverEverythingOnce) {
  BoundedQueue<int> q(4);
  std::vector<std::thread> producers;
  for (int p = 0; p < 4; ++p)
    producers.emplace_back([&, p] {
      for (int i = 0; i < 1000; ++i) q.Push(p * 1000 + i);
    });
  std::vector<int> seen(4000, 0);
  for (int i = 0; i < 4000; ++i) ++seen[*q.Pop()];
  for (auto& t : producers) t.join();
  for (int c : seen) EXPECT_EQ(c, 1);
}

}  // namespace
}  // namespace dslam::common
