#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <vector>

#include "common/binary_io.h"
#include "common/csv.h"
#include "common/rng.h"
#include "common/run_dir.h"
#include "common/stats.h"
#include "common/transition.h"
#include "tests/common/temp_dir.h"

namespace es {
namespace {

std::string temp_path(const std::string& name) {
  static const test::TempDir dir("es_common_test");  // removed when the process exits
  return (dir.path() / name).string();
}

TEST(Rng, SameSeedSameStreamDifferentSeedDifferentStream) {
  Rng a(42), b(42), c(43);
  for (int i = 0; i < 100; ++i) {
    const uint64_t x = a.next_u64();
    EXPECT_EQ(x, b.next_u64());
    EXPECT_NE(x, c.next_u64());
  }
}

TEST(Rng, DistributionsHaveTheRightMoments) {
  Rng rng(1);
  const int n = 200000;
  double sum = 0, sq = 0, usum = 0;
  for (int i = 0; i < n; ++i) {
    const double z = rng.normal();
    sum += z;
    sq += z * z;
    const double u = rng.uniform(-1.0, 3.0);
    ASSERT_GE(u, -1.0);
    ASSERT_LT(u, 3.0);
    usum += u;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(sq / n, 1.0, 0.01);
  EXPECT_NEAR(usum / n, 1.0, 0.01);
  std::vector<int> counts(7, 0);
  for (int i = 0; i < 70000; ++i) ++counts[rng.below(7)];
  for (int c : counts) EXPECT_NEAR(c, 10000, 400);
}

TEST(Rng, SaveLoadContinuesTheStream) {
  Rng a(9);
  a.normal();  // leaves a cached Box–Muller draw, which must be saved too
  std::stringstream s;
  BinaryWriter w(s);
  a.save(w);
  Rng b(0);
  BinaryReader r(s, "rng");
  b.load(r);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(a.normal(), b.normal());
}

TEST(Crc32, KnownVectors) {
  // The standard check value of CRC-32/ISO-HDLC, and two more from zlib's crc32().
  EXPECT_EQ(crc32("123456789", 9), 0xCBF43926u);
  EXPECT_EQ(crc32("", 0), 0u);
  EXPECT_EQ(crc32("a", 1), 0xE8B7BE43u);
  EXPECT_EQ(crc32("The quick brown fox jumps over the lazy dog", 43), 0x414FA339u);
}

TEST(Crc32, SeedChainsAcrossPieces) {
  const char text[] = "The quick brown fox jumps over the lazy dog";
  for (size_t split = 0; split <= 43; ++split) {
    EXPECT_EQ(crc32(text + split, 43 - split, crc32(text, split)), 0x414FA339u) << "split at " << split;
  }
  EXPECT_EQ(crc32(nullptr, 0, 0x414FA339u), 0x414FA339u) << "an empty piece (an empty vector's data) continues it";
}

TEST(Crc32c, KnownVectors) {
  // The check value of CRC-32C, and RFC 3720's (iSCSI) 32-byte test patterns, by both ways of computing it.
  std::array<unsigned char, 32> zeros{}, ones{}, ascending{};
  ones.fill(0xFF);
  for (size_t i = 0; i < ascending.size(); ++i) ascending[i] = static_cast<unsigned char>(i);
  for (const auto f : {&crc32c, &crc32c_by_table}) {
    EXPECT_EQ(f("123456789", 9, 0), 0xE3069283u);
    EXPECT_EQ(f("", 0, 0), 0u);
    EXPECT_EQ(f(zeros.data(), zeros.size(), 0), 0x8A9136AAu);
    EXPECT_EQ(f(ones.data(), ones.size(), 0), 0x62A8AB43u);
    EXPECT_EQ(f(ascending.data(), ascending.size(), 0), 0x46DD794Eu);
    EXPECT_EQ(f(nullptr, 0, 0x46DD794Eu), 0x46DD794Eu) << "an empty piece continues it";
  }
}

TEST(Crc32c, InstructionAgreesWithTableAtEveryLengthAndAlignment) {
  std::vector<unsigned char> bytes(600);
  Rng rng(7);
  for (unsigned char& b : bytes) b = static_cast<unsigned char>(rng.next_u64());
  for (size_t offset = 0; offset < 8; ++offset)
    for (size_t size = 0; offset + size <= 300; ++size) {
      const unsigned char* p = bytes.data() + offset;
      const uint32_t whole = crc32c_by_table(p, size);
      ASSERT_EQ(crc32c(p, size), whole) << "offset " << offset << ", size " << size;
      const size_t split = size / 3;
      ASSERT_EQ(crc32c(p + split, size - split, crc32c(p, split)), whole) << "chained at " << split;
    }
}

// A frame holding one length-prefixed string, and the string read back from one.
void write_text_frame(const std::string& path, const std::string& text, std::string_view magic = "ESTEST",
                      uint32_t version = 3) {
  write_framed_file(path, magic, version, [&](BinaryWriter& w) { w.string(text); });
}
std::string read_text_frame(const std::string& path, std::string_view magic = "ESTEST", uint32_t oldest = 3,
                            uint32_t newest = 3, uint32_t* found = nullptr) {
  std::string text;
  read_framed_file(path, magic, oldest, newest, [&](BinaryReader& r, uint32_t version) {
    text = r.string("text", 1 << 24);
    if (found) *found = version;
  });
  return text;
}

std::string refusal(const std::function<void()>& read) {
  try {
    read();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "accepted";
}

TEST(FramedFile, RoundTripsAndRefusesCorruptTruncatedOrForeignFiles) {
  const std::string path = temp_path("frame.bin");
  const std::string payload = "some payload bytes \x01\x02\x03";
  write_text_frame(path, payload);
  EXPECT_EQ(read_text_frame(path), payload);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  EXPECT_EQ(std::filesystem::file_size(path), 24 + 8 + payload.size()) << "header, length, text";

  auto expect_refused = [&](const std::string& needle, auto&&... args) {
    const std::string what = refusal([&] { read_text_frame(path, args...); });
    EXPECT_NE(what.find(path + ": "), std::string::npos) << what;
    EXPECT_NE(what.find(needle), std::string::npos) << what;
  };
  expect_refused("wrong magic", "OTHER");
  expect_refused("format version 3", "ESTEST", 4u, 4u);
  uint32_t found = 0;
  EXPECT_EQ(read_text_frame(path, "ESTEST", 2, 4, &found), payload) << "a reader of versions 2 to 4";
  EXPECT_EQ(found, 3u);
  expect_refused("format version 3, this build reads version 4 to 5", "ESTEST", 4u, 5u);
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(-3, std::ios::end);
    f.put('X');
  }
  expect_refused("checksum", "ESTEST");
  std::filesystem::resize_file(path, std::filesystem::file_size(path) - 5);
  expect_refused("truncated", "ESTEST");
  std::filesystem::remove(path);
  expect_refused("cannot open", "ESTEST");
}

// Where a corrupt payload makes its reader fail first (a length gone huge), the file is still called corrupt:
// the reader's complaint is about bytes that were never written.
TEST(FramedFile, ACorruptPayloadIsRefusedAsCorruptWhateverItsReaderSaid) {
  const std::string path = temp_path("corrupt-length.bin");
  write_text_frame(path, "twelve bytes");
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(24 + 7);  // the top byte of the string's u64 length
    f.put('\x7f');
  }
  const std::string what = refusal([&] { read_text_frame(path); });
  EXPECT_NE(what.find("checksum mismatch"), std::string::npos) << what;
}

TEST(FramedFile, APayloadNotReadToItsEndIsRefused) {
  const std::string path = temp_path("left-over.bin");
  write_framed_file(path, "ESTEST", 3, [](BinaryWriter& w) {
    w.pod<uint32_t>(7);
    w.string("unread");
  });
  const std::string what =
      refusal([&] { read_framed_file(path, "ESTEST", 3, 3, [](BinaryReader& r, uint32_t) { r.pod<uint32_t>("n"); }); });
  EXPECT_NE(what.find("14 bytes left over after the payload"), std::string::npos) << what;
}

// Large pieces stream straight between the caller's memory and the file, small ones through a buffer: a payload
// of both, read back in other pieces than it was written in, comes back bit for bit.
TEST(FramedFile, StreamsLargeAndSmallPiecesAlike) {
  const std::string path = temp_path("pieces.bin");
  std::vector<uint32_t> big(3 << 20);  // 12 MB, past any buffer
  for (size_t i = 0; i < big.size(); ++i) big[i] = static_cast<uint32_t>(i * 2654435761u);
  write_framed_file(path, "ESTEST", 3, [&](BinaryWriter& w) {
    for (uint32_t i = 0; i < 1000; ++i) w.pod<uint32_t>(i);
    w.bytes(big.data(), big.size() * sizeof(uint32_t));
    w.string("tail");
  });
  std::vector<char> expected(4000 + big.size() * sizeof(uint32_t));
  for (uint32_t i = 0; i < 1000; ++i) std::memcpy(expected.data() + 4 * i, &i, 4);
  std::memcpy(expected.data() + 4000, big.data(), big.size() * sizeof(uint32_t));
  std::vector<char> back(expected.size());
  std::string tail;
  read_framed_file(path, "ESTEST", 3, 3, [&](BinaryReader& r, uint32_t) {
    for (const auto& [from, to] : {std::pair<size_t, size_t>{0, 1332}, {1332, 4006}, {4006, back.size()}})
      r.bytes(back.data() + from, to - from, "piece");
    tail = r.string("tail");
  });
  EXPECT_TRUE(back == expected);
  EXPECT_EQ(tail, "tail");
}

TEST(FramedFile, APartThatFailsIsNamedWithTheFileAndLeavesNothingBeside) {
  const std::string path = temp_path("failed-part.bin");
  write_text_frame(path, "the last good state");
  const std::string what = refusal([&] {
    write_framed_file(path, "ESTEST", 3, [](BinaryWriter& w) {
      w.string("half");
      throw std::runtime_error("adam state: write failed");
    });
  });
  EXPECT_EQ(what, path + ": adam state: write failed");
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  EXPECT_EQ(read_text_frame(path), "the last good state");
}

TEST(FramedFile, AFailedWriteLeavesThePreviousFileWholeAndSaysWhy) {
  const std::string path = temp_path("kept.bin");
  write_text_frame(path, "the last good state");
  // A file size limit makes the next write fail part way, as a full disk does (EFBIG rather than ENOSPC).
  rlimit limit{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &limit), 0);
  const rlimit small{.rlim_cur = 4096, .rlim_max = limit.rlim_max};
  const auto on_xfsz = std::signal(SIGXFSZ, SIG_IGN);  // else the kernel kills the writer
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  std::string error;
  try {
    write_text_frame(path, std::string(1 << 20, 'x'));
  } catch (const std::runtime_error& e) {
    error = e.what();
  }
  ::setrlimit(RLIMIT_FSIZE, &limit);
  std::signal(SIGXFSZ, on_xfsz);
  EXPECT_NE(error.find(path + ": write failed"), std::string::npos) << "error: '" << error << "'";
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp")) << "the part-written file stays";
  EXPECT_EQ(read_text_frame(path), "the last good state");
}

TEST(Csv, WritesHeaderRowsAndAppendsOnlyUnderTheSameHeader) {
  const std::string path = temp_path("m.csv");
  std::filesystem::remove(path);
  {
    CsvWriter w(path, {"a", "b"});
    w.row({1, 0.25});
    EXPECT_THROW(w.row({1}), std::logic_error);
  }
  {
    CsvWriter w(path, {"a", "b"}, CsvResume{"a", 1});
    w.row({2, std::nan("")});
  }
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(ss.str(), "a,b\n1,0.25\n2,nan\n");
  EXPECT_THROW(CsvWriter(path, {"a", "c"}, CsvResume{"a", 1}), std::runtime_error);
}

// A process that died after its checkpoint at step 20 had written rows to 40 and half of another: the resumed
// run writes steps 21 on again, so the file continues from the checkpoint's last row.
TEST(Csv, ResumeDropsTheRowsPastTheCheckpointAndATornLine) {
  const std::string path = temp_path("resume.csv");
  {
    std::ofstream out(path, std::ios::trunc);
    out << "env_steps,x\n10,1\n20,2\n30,3\n40,4\n50,";
  }
  const auto read = [&] {
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  {
    CsvWriter w(path, {"env_steps", "x"}, resume_at_env_step(20));
    EXPECT_EQ(w.dropped_rows(), 3) << "30, 40 and the torn row";
    w.row({30, 5});
  }
  EXPECT_EQ(read(), "env_steps,x\n10,1\n20,2\n30,5\n");
  {
    CsvWriter w(path, {"env_steps", "x"}, resume_at_env_step(30));
    EXPECT_EQ(w.dropped_rows(), 0);
  }
  EXPECT_EQ(read(), "env_steps,x\n10,1\n20,2\n30,5\n");
  EXPECT_THROW(CsvWriter(path, {"env_steps", "x"}, CsvResume{"updates", 1}), std::logic_error);
  std::filesystem::remove(path);
  CsvWriter fresh(path, {"env_steps", "x"}, resume_at_env_step(20));
  EXPECT_EQ(fresh.dropped_rows(), 0);
  EXPECT_EQ(read(), "env_steps,x\n") << "a missing file is created";
}

// Two processes on one run would interleave its CSVs and overwrite each other's checkpoints. flock locks belong to
// the open file, so a second RunDir in this process stands for the second process.
TEST(RunDir, OneHolderAtATimeNamedByPid) {
  const std::string path = temp_path("locked-run");
  std::filesystem::remove_all(path);
  {
    RunDir first(path, false);
    const RunDir copy = first;  // what a Trainer holds: it shares the lock
    std::ofstream(copy.file("eval.csv")) << "env_steps\n";
    try {
      RunDir second(path, true);
      ADD_FAILURE() << "a second holder was let in";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("in use by another process (pid " + std::to_string(::getpid()) + ")"),
                std::string::npos)
          << e.what();
    }
  }
  EXPECT_NO_THROW(RunDir(path, true)) << "the lock goes with the last copy";
  std::filesystem::remove_all(path);
}

TEST(Transition, ValidateNamesTheProblem) {
  TransitionBatch b;
  b.resize(2, 1, 3);
  b.obs.setZero();
  b.next_obs.setZero();
  b.action.setZero();
  b.reward.setZero();
  b.terminated.setZero();
  b.truncated.setZero();
  EXPECT_EQ(validate(b, 2, 1), "");
  EXPECT_NE(validate(b, 3, 1).find("observation dimension 2"), std::string::npos);
  EXPECT_NE(validate(b, 2, 2).find("action dimension 1"), std::string::npos);
  b.reward(2) = INFINITY;
  EXPECT_NE(validate(b, 2, 1).find("reward[0, transition 2]"), std::string::npos);
}

TEST(MeanStd, IsTheMeanAndThePopulationStd) {
  const std::vector<double> returns{1.0, 2.0, 6.0};
  const MeanStd r = mean_std(returns);
  EXPECT_DOUBLE_EQ(r.mean, 3.0);
  EXPECT_DOUBLE_EQ(r.std, std::sqrt(14.0 / 3.0));  // (4 + 1 + 9) / 3: divided by n, not n − 1
  const MeanStd none = mean_std({});
  EXPECT_EQ(none.mean, 0.0);
  EXPECT_EQ(none.std, 0.0);
}

}  // namespace
}  // namespace es
