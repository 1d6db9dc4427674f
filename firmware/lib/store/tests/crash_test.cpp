// Power-loss test after SQLite's crash tests (test/crash9.test): run the writer in a child, kill it
// with SIGKILL at the 1st, 2nd, 3rd ... commit and at random moments (including inside close()),
// then run recovery and check, every time, that the database is intact, that every frame the child
// saw committed is there, that frames are contiguous with the right content, and that the manifest
// verifies.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <random>

#include "poolcap/store.h"
#include "test_util.h"

using namespace poolcap::store;

namespace {

// Child: writes frames forever (or closes after close_after frames), reporting after every commit
// how many frames are durable. Never returns.
[[noreturn]] void child_writer(const std::string& root, int report_fd, uint32_t close_after) {
  Options opt;
  opt.commit_interval_ms = 5;
  opt.reserve_bytes = 0;
  SessionWriter w(root, time(nullptr), {{"fps", 120.0}}, opt);
  std::mt19937 rng(1234);
  for (uint32_t seq = 0;; ++seq) {
    Frame f;
    f.sequence = seq;
    f.timestamp_ns = int64_t(seq) * 8333333;
    f.receive_ns = f.timestamp_ns;
    f.mask.assign(200 + seq % 300, uint8_t(seq * 7));
    w.add_frame(f);
    if (seq % 37 == 0) w.add_event({f.timestamp_ns, "mark", int64_t(seq), {{"n", seq}}});
    timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    if (w.commit(int64_t(now.tv_sec) * 1000000000LL + now.tv_nsec)) {
      uint64_t n = w.stats().frames;
      if (write(report_fd, &n, sizeof n) != sizeof n) _exit(3);
    }
    if (close_after && seq + 1 == close_after) {
      // Everything is committed before close begins (the test kills the writer inside close):
      // the frames added since the last 5 ms commit would otherwise become durable only there.
      if (w.commit(0, /*force=*/true)) {
        uint64_t n = w.stats().frames;
        if (write(report_fd, &n, sizeof n) != sizeof n) _exit(3);
      }
      uint64_t closing = ~0ull;
      if (write(report_fd, &closing, sizeof closing) != sizeof closing) _exit(3);
      w.close();
      uint64_t closed = ~0ull - 1;
      if (write(report_fd, &closed, sizeof closed) != sizeof closed) _exit(3);
      pause();
    }
    usleep(200);
  }
}

struct Outcome {
  uint64_t committed = 0;  // frames the child saw committed before the kill
};

// Runs one child and kills it after `commits` reports, or after `delay_us` when commits == 0.
Outcome run_and_kill(const std::string& root, int commits, int delay_us, uint32_t close_after) {
  int p[2];
  EXPECT_EQ(pipe(p), 0);
  pid_t pid = fork();
  if (pid == 0) {
    close(p[0]);
    child_writer(root, p[1], close_after);
  }
  close(p[1]);
  Outcome o;
  if (commits > 0) {
    for (int i = 0; i < commits; ++i) {
      uint64_t n;
      if (read(p[0], &n, sizeof n) != sizeof n) break;
      if (n < ~0ull - 1) o.committed = n;
    }
  } else {
    usleep(delay_us);
  }
  kill(pid, SIGKILL);
  // Drain reports written before the kill landed: they were committed too.
  uint64_t n;
  while (read(p[0], &n, sizeof n) == sizeof n)
    if (n < ~0ull - 1) o.committed = n;
  close(p[0]);
  int status;
  waitpid(pid, &status, 0);
  return o;
}

void check_session(const std::string& root, const Outcome& o, const std::string& what) {
  auto rec = recover(root);
  auto names = list_sessions(root);
  if (names.empty()) {
    // Killed before the directory existed (or the empty directory was removed): nothing committed.
    EXPECT_EQ(o.committed, 0u) << what;
    return;
  }
  ASSERT_EQ(names.size(), 1u) << what;
  std::string dir = root + "/" + names[0];
  auto m = read_manifest(dir);
  ASSERT_TRUE(m.is_object()) << what << ": no manifest after recovery: " << (rec.empty() ? "" : rec[0].note);
  if (!rec.empty()) {
    EXPECT_TRUE(rec[0].integrity_ok) << what << ": " << rec[0].note;
    EXPECT_TRUE(rec[0].state == "recovered" || rec[0].state == "complete") << what;
  }
  std::string db = dir + "/session.sqlite";
  EXPECT_EQ(query_text(db, "PRAGMA integrity_check"), "ok") << what;
  long long frames = query_int(db, "SELECT count(*) FROM frames");
  EXPECT_GE(frames, (long long)o.committed) << what << ": a committed frame was lost";
  EXPECT_EQ(m["frames"].get<long long>(), frames) << what;
  // Contiguous 0..n-1 and the bytes are the ones written.
  if (frames > 0) {
    EXPECT_EQ(query_int(db, "SELECT max(sequence) FROM frames"), frames - 1) << what;
    EXPECT_EQ(query_int(db, "SELECT count(*) FROM frames WHERE length(mask) != 200 + sequence % 300"), 0) << what;
  }
  EXPECT_EQ(query_int(db, "SELECT count(*) FROM events WHERE kind='mark' AND sequence % 37 != 0"), 0) << what;
  if (m["state"] == "recovered") {
    EXPECT_EQ(query_int(db, "SELECT count(*) FROM events WHERE kind='recovered'"), 1) << what;
  }
  for (auto& f : m["files"]) EXPECT_EQ(f["sha256"], sha256_file(dir + "/" + f["path"].get<std::string>())) << what;
  // Recovery is idempotent: a second start-up changes nothing.
  EXPECT_TRUE(recover(root).empty()) << what;
}

}  // namespace

TEST(CrashRecovery, KillAtEachOfTheFirstCommits) {
  for (int k : {1, 2, 3, 5, 8, 13}) {
    std::string root = make_temp_dir();
    Outcome o = run_and_kill(root, k, 0, 0);
    EXPECT_GT(o.committed, 0u);
    check_session(root, o, "kill after commit " + std::to_string(k));
    rm_rf(root);
  }
}

TEST(CrashRecovery, KillAtRandomMoments) {
  std::mt19937 rng(20261212);
  for (int seed = 0; seed < 8; ++seed) {
    std::string root = make_temp_dir();
    int delay = std::uniform_int_distribution<int>(0, 60000)(rng);
    Outcome o = run_and_kill(root, 0, delay, 0);
    check_session(root, o, "seed " + std::to_string(seed) + " delay " + std::to_string(delay) + " us");
    rm_rf(root);
  }
}

TEST(CrashRecovery, KillWhileClosing) {
  // close() after 60 frames; the kill lands somewhere in or after close (several offsets).
  for (int extra_us : {0, 300, 1000, 3000, 10000}) {
    std::string root = make_temp_dir();
    int p_reports = 0;
    (void)p_reports;
    Outcome o;
    {
      int p[2];
      ASSERT_EQ(pipe(p), 0);
      pid_t pid = fork();
      if (pid == 0) {
        close(p[0]);
        child_writer(root, p[1], 60);
      }
      close(p[1]);
      uint64_t n;
      while (read(p[0], &n, sizeof n) == sizeof n) {
        if (n == ~0ull) break;  // closing
        o.committed = n;
      }
      usleep(extra_us);
      kill(pid, SIGKILL);
      close(p[0]);
      int st;
      waitpid(pid, &st, 0);
    }
    check_session(root, o, "kill " + std::to_string(extra_us) + " us into close");
    auto names = list_sessions(root);
    ASSERT_EQ(names.size(), 1u);
    // Every frame was committed before close began; none may be missing whatever the state.
    EXPECT_EQ(query_int(root + "/" + names[0] + "/session.sqlite", "SELECT count(*) FROM frames"), 60);
    rm_rf(root);
  }
}
