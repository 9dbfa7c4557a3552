#include "deepig/a3c/checkpoint.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <stdexcept>
#include <system_error>

namespace deepig::a3c {

namespace {

constexpr char kMagic[8] = {'D', 'E', 'E', 'P', 'I', 'G', 'C', 'K'};

uint64_t Fnv1a(const char* data, size_t n) {
  uint64_t h = 0xcbf29ce484222325ULL;
  for (size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= 0x100000001b3ULL;
  }
  return h;
}

class Writer {
 public:
  template <typename T>
  void Put(const T& v) {
    const char* p = reinterpret_cast<const char*>(&v);
    buf_.insert(buf_.end(), p, p + sizeof(T));
  }
  template <typename T>
  void PutArray(const std::vector<T>& v) {
    const char* p = reinterpret_cast<const char*>(v.data());
    buf_.insert(buf_.end(), p, p + v.size() * sizeof(T));
  }
  void PutBytes(const std::string& s) {
    Put<uint64_t>(s.size());
    buf_.insert(buf_.end(), s.begin(), s.end());
  }
  std::vector<char>& buffer() { return buf_; }

 private:
  std::vector<char> buf_;
};

class Reader {
 public:
  Reader(const std::string& path, const char* data, size_t n)
      : path_(path), p_(data), end_(data + n) {}
  template <typename T>
  T Get() {
    Need(sizeof(T));
    T v;
    std::memcpy(&v, p_, sizeof(T));
    p_ += sizeof(T);
    return v;
  }
  template <typename T>
  void GetArray(size_t count, std::vector<T>* out) {
    if (count > static_cast<size_t>(end_ - p_) / sizeof(T)) Truncated();
    out->resize(count);
    std::memcpy(out->data(), p_, count * sizeof(T));
    p_ += count * sizeof(T);
  }
  std::string GetBytes() {
    const uint64_t n = Get<uint64_t>();
    if (n > static_cast<uint64_t>(end_ - p_)) Truncated();
    std::string s(p_, p_ + n);
    p_ += n;
    return s;
  }
  [[noreturn]] void Truncated() const {
    throw std::invalid_argument("checkpoint '" + path_ + "' is truncated");
  }

 private:
  void Need(size_t n) const {
    if (static_cast<size_t>(end_ - p_) < n) Truncated();
  }
  std::string path_;
  const char* p_;
  const char* end_;
};

int32_t I32(int v) { return static_cast<int32_t>(v); }

}  // namespace

std::string DescribeNetwork(const nn::ActorCriticConfig& n) {
  std::ostringstream os;
  os << "input " << n.in_height << "x" << n.in_width << ", " << n.conv_layers << " conv x "
     << n.channels << ", LSTM " << n.hidden << ", " << n.actions << " actions";
  return os.str();
}

namespace {

size_t NonFinite(const std::vector<float>& v) {
  size_t bad = 0;
  for (float x : v) bad += std::isfinite(x) ? 0 : 1;
  return bad;
}

}  // namespace

void SaveCheckpoint(const std::string& path, const Checkpoint& ck) {
  if (NonFinite(ck.params) > 0) {
    throw std::invalid_argument("refusing to save a checkpoint with " +
                                std::to_string(NonFinite(ck.params)) + " NaN or inf parameters");
  }
  const nn::ActorCriticLayout layout(ck.net);
  if (ck.params.size() != layout.num_params()) {
    throw std::invalid_argument("checkpoint parameters do not match the network layout");
  }
  const size_t tensors = layout.params().size();
  if (ck.has_optimizer &&
      (ck.adam_m.size() != ck.params.size() || ck.adam_v.size() != ck.params.size() ||
       ck.adam_steps.size() != tensors)) {
    throw std::invalid_argument("checkpoint optimiser state does not match the network layout");
  }
  Writer w;
  w.buffer().insert(w.buffer().end(), kMagic, kMagic + 8);
  w.Put<uint32_t>(kCheckpointVersion);
  for (int v : {ck.net.in_height, ck.net.in_width, ck.net.channels, ck.net.conv_layers,
                ck.net.hidden, ck.net.actions}) {
    w.Put<int32_t>(I32(v));
  }
  w.Put<uint64_t>(layout.Signature());
  w.Put<int64_t>(ck.updates);
  w.Put<int64_t>(ck.env_steps);
  w.Put<int64_t>(ck.episodes);
  w.Put<double>(ck.wall_seconds);
  w.PutBytes(ck.metadata);
  w.Put<uint64_t>(ck.params.size());
  w.Put<uint64_t>(tensors);
  w.PutArray(ck.params);
  w.Put<uint8_t>(ck.has_optimizer ? 1 : 0);
  if (ck.has_optimizer) {
    w.PutArray(ck.adam_m);
    w.PutArray(ck.adam_v);
    w.PutArray(ck.adam_steps);
  }
  std::vector<char>& buf = w.buffer();
  const uint64_t sum = Fnv1a(buf.data(), buf.size());
  w.Put<uint64_t>(sum);

  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) {
    throw std::invalid_argument("cannot write checkpoint '" + tmp + "': " + std::strerror(errno));
  }
  size_t done = 0;
  while (done < buf.size()) {
    const ssize_t k = ::write(fd, buf.data() + done, buf.size() - done);
    if (k < 0) {
      if (errno == EINTR) continue;
      const std::string err = std::strerror(errno);
      ::close(fd);
      ::unlink(tmp.c_str());
      throw std::invalid_argument("cannot write checkpoint '" + tmp + "': " + err);
    }
    done += static_cast<size_t>(k);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    ::unlink(tmp.c_str());
    throw std::invalid_argument("cannot flush checkpoint '" + tmp + "'");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string err = std::strerror(errno);
    ::unlink(tmp.c_str());
    throw std::invalid_argument("cannot move checkpoint into place at '" + path + "': " + err);
  }
}

Checkpoint LoadCheckpoint(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw std::invalid_argument("cannot read checkpoint '" + path + "': it is a directory");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument("cannot open checkpoint '" + path + "'");
  const std::vector<char> buf((std::istreambuf_iterator<char>(in)),
                              std::istreambuf_iterator<char>());
  if (buf.size() < 8 || std::memcmp(buf.data(), kMagic, 8) != 0) {
    throw std::invalid_argument("'" + path + "' is not a DeepIG checkpoint");
  }
  Reader r(path, buf.data() + 8, buf.size() - 8);
  const uint32_t version = r.Get<uint32_t>();
  if (version != kCheckpointVersion) {
    throw std::invalid_argument("checkpoint '" + path + "' has format version " +
                                std::to_string(version) + "; this DeepIG reads version " +
                                std::to_string(kCheckpointVersion));
  }
  if (buf.size() < 8 + sizeof(uint64_t)) r.Truncated();
  Checkpoint ck;
  int32_t net[6];
  for (int32_t& v : net) v = r.Get<int32_t>();
  for (int32_t v : net) {
    if (v < 1 || v > 1 << 16) {
      throw std::invalid_argument("checkpoint '" + path + "' is corrupted (bad network shape)");
    }
  }
  ck.net = {net[0], net[1], net[2], net[3], net[4], net[5]};
  const uint64_t signature = r.Get<uint64_t>();
  ck.updates = r.Get<int64_t>();
  ck.env_steps = r.Get<int64_t>();
  ck.episodes = r.Get<int64_t>();
  ck.wall_seconds = r.Get<double>();
  ck.metadata = r.GetBytes();
  const uint64_t n = r.Get<uint64_t>();
  const uint64_t tensors = r.Get<uint64_t>();
  r.GetArray(static_cast<size_t>(n), &ck.params);
  ck.has_optimizer = r.Get<uint8_t>() != 0;
  if (ck.has_optimizer) {
    r.GetArray(static_cast<size_t>(n), &ck.adam_m);
    r.GetArray(static_cast<size_t>(n), &ck.adam_v);
    r.GetArray(static_cast<size_t>(tensors), &ck.adam_steps);
  }
  const size_t body = buf.size() - sizeof(uint64_t);
  const uint64_t stored = r.Get<uint64_t>();
  if (Fnv1a(buf.data(), body) != stored) {
    throw std::invalid_argument("checkpoint '" + path +
                                "' is corrupted (checksum mismatch) or truncated");
  }
  const nn::ActorCriticLayout layout(ck.net);
  if (layout.Signature() != signature || layout.num_params() != n ||
      layout.params().size() != tensors) {
    throw std::invalid_argument("checkpoint '" + path +
                                "' does not describe a consistent network layout");
  }
  const size_t bad = NonFinite(ck.params) + NonFinite(ck.adam_m) + NonFinite(ck.adam_v);
  if (bad > 0) {
    throw std::invalid_argument("checkpoint '" + path + "' holds " + std::to_string(bad) +
                                " NaN or inf parameter or optimiser values");
  }
  return ck;
}

void RequireNetwork(const Checkpoint& ck, const nn::ActorCriticConfig& e) {
  const auto& n = ck.net;
  if (n.in_height != e.in_height || n.in_width != e.in_width || n.channels != e.channels ||
      n.conv_layers != e.conv_layers || n.hidden != e.hidden || n.actions != e.actions) {
    throw std::invalid_argument("checkpoint is for another architecture (" + DescribeNetwork(n) +
                                "), expected " + DescribeNetwork(e));
  }
}

}  // namespace deepig::a3c
