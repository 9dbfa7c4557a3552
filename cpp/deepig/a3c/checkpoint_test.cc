#include "deepig/a3c/checkpoint.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace deepig::a3c {
namespace {

std::string TempPath(const std::string& name) {
  return "/tmp/deepig_ck_" + std::to_string(::getpid()) + "_" + name;
}

Checkpoint Sample(const nn::ActorCriticConfig& net) {
  const nn::ActorCriticLayout layout(net);
  Checkpoint ck;
  ck.net = net;
  ck.params.resize(layout.num_params());
  for (size_t i = 0; i < ck.params.size(); ++i) ck.params[i] = 0.001f * static_cast<float>(i % 997);
  ck.has_optimizer = true;
  ck.adam_m.assign(ck.params.size(), 0.5f);
  ck.adam_v.assign(ck.params.size(), 0.25f);
  ck.adam_steps.assign(layout.params().size(), 7);
  ck.updates = 123;
  ck.env_steps = 45678;
  ck.episodes = 9;
  ck.wall_seconds = 12.5;
  ck.metadata = "{\"task\": \"boxes\"}";
  return ck;
}

std::vector<char> ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<char>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void WriteAll(const std::string& path, const std::vector<char>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

void ExpectRejected(const std::string& path, const std::string& what) {
  try {
    LoadCheckpoint(path);
    FAIL() << "accepted a bad checkpoint";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

TEST(CheckpointTest, RoundTripAndNoTemporaryLeft) {
  const std::string path = TempPath("ok.ckpt");
  const Checkpoint ck = Sample({});
  SaveCheckpoint(path, ck);
  EXPECT_NE(::access((path + ".tmp").c_str(), F_OK), 0);
  const Checkpoint back = LoadCheckpoint(path);
  EXPECT_EQ(back.params, ck.params);
  EXPECT_EQ(back.adam_m, ck.adam_m);
  EXPECT_EQ(back.adam_v, ck.adam_v);
  EXPECT_EQ(back.adam_steps, ck.adam_steps);
  EXPECT_EQ(back.updates, 123);
  EXPECT_EQ(back.env_steps, 45678);
  EXPECT_EQ(back.episodes, 9);
  EXPECT_DOUBLE_EQ(back.wall_seconds, 12.5);
  EXPECT_EQ(back.metadata, ck.metadata);
  EXPECT_NO_THROW(RequireNetwork(back, nn::ActorCriticConfig{}));
  std::remove(path.c_str());
}

TEST(CheckpointTest, RefusesNonFiniteParametersAndDirectories) {
  Checkpoint ck = Sample({});
  ck.params[5] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(SaveCheckpoint(TempPath("nan.ckpt"), ck), std::invalid_argument);
  // A file whose optimiser state holds an inf (written before the check existed, or by
  // hand): patch a good file and recompute its checksum (FNV-1a, last 8 bytes).
  const std::string path = TempPath("inf.ckpt");
  Checkpoint good = Sample({});
  good.adam_v[0] = 1234.5f;
  SaveCheckpoint(path, good);
  std::vector<char> bytes = ReadAll(path);
  const float marker = 1234.5f, inf = std::numeric_limits<float>::infinity();
  char pattern[4], patch[4];
  std::memcpy(pattern, &marker, 4);
  std::memcpy(patch, &inf, 4);
  auto at = std::search(bytes.begin(), bytes.end(), pattern, pattern + 4);
  ASSERT_NE(at, bytes.end());
  std::copy(patch, patch + 4, at);
  uint64_t h = 0xcbf29ce484222325ULL;
  for (size_t i = 0; i < bytes.size() - 8; ++i) {
    h = (h ^ static_cast<uint8_t>(bytes[i])) * 0x100000001b3ULL;
  }
  std::memcpy(bytes.data() + bytes.size() - 8, &h, 8);
  WriteAll(path, bytes);
  ExpectRejected(path, "NaN or inf");
  std::remove(path.c_str());
  ExpectRejected("/tmp", "directory");
}

TEST(CheckpointTest, RejectsTruncatedCorruptedForeignAndOtherArchitecture) {
  const std::string path = TempPath("bad.ckpt");
  SaveCheckpoint(path, Sample({}));
  const std::vector<char> good = ReadAll(path);

  for (size_t keep : {size_t{4}, size_t{20}, good.size() / 2, good.size() - 3}) {
    WriteAll(path, std::vector<char>(good.begin(), good.begin() + static_cast<long>(keep)));
    if (keep < 8) {
      ExpectRejected(path, "not a DeepIG checkpoint");
    } else {
      ExpectRejected(path, "truncated");
    }
  }
  std::vector<char> flipped = good;
  flipped[good.size() / 2] ^= 0x10;
  WriteAll(path, flipped);
  ExpectRejected(path, "checksum");
  WriteAll(path, std::vector<char>{'h', 'e', 'l', 'l', 'o', ' ', 'w', 'o', 'r', 'l', 'd'});
  ExpectRejected(path, "not a DeepIG checkpoint");
  std::vector<char> future = good;
  future[8] = 99;  // version
  WriteAll(path, future);
  ExpectRejected(path, "version");
  ExpectRejected(TempPath("missing.ckpt"), "cannot open");

  nn::ActorCriticConfig small;
  small.in_height = 10;
  small.in_width = 10;
  SaveCheckpoint(path, Sample(small));
  const Checkpoint other = LoadCheckpoint(path);
  try {
    RequireNetwork(other, nn::ActorCriticConfig{});
    FAIL() << "accepted another architecture";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("another architecture"), std::string::npos);
  }
  // A network that differs only in its LSTM size is another architecture too, and its
  // size survives the round trip.
  nn::ActorCriticConfig narrow;
  narrow.hidden = 24;
  SaveCheckpoint(path, Sample(narrow));
  const Checkpoint loaded = LoadCheckpoint(path);
  EXPECT_EQ(loaded.net.hidden, 24);
  EXPECT_NO_THROW(RequireNetwork(loaded, narrow));
  try {
    RequireNetwork(loaded, nn::ActorCriticConfig{});
    FAIL() << "accepted another LSTM size";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("LSTM 24"), std::string::npos) << e.what();
  }
  // Likewise the filters of the convolutions.
  nn::ActorCriticConfig wide;
  wide.channels = 48;
  SaveCheckpoint(path, Sample(wide));
  const Checkpoint loaded_wide = LoadCheckpoint(path);
  EXPECT_EQ(loaded_wide.net.channels, 48);
  EXPECT_NO_THROW(RequireNetwork(loaded_wide, wide));
  EXPECT_THROW(RequireNetwork(loaded_wide, nn::ActorCriticConfig{}), std::invalid_argument);
  std::remove(path.c_str());
}

}  // namespace
}  // namespace deepig::a3c
