#include "common/core/file_format.h"

#include <fcntl.h>
#include <unistd.h>

#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

namespace dslam::common {
namespace {

std::string Errno() { return std::strerror(errno); }

// Makes a rename or a new file in `path`'s directory durable.
Status SyncDirectoryOf(const std::string& path) {
  std::string dir = std::filesystem::path(path).parent_path().string();
  if (dir.empty()) dir = ".";
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return Status::Error("cannot open directory " + dir + ": " + Errno());
  const bool synced = ::fsync(fd) == 0;
  const std::string why = synced ? "" : Errno();
  ::close(fd);
  return synced ? Status::Ok() : Status::Error("cannot sync directory " + dir + ": " + why);
}

}  // namespace

void AppendLe(uint64_t value, int bytes, std::string* out) {
  for (int i = 0; i < bytes; ++i) out->push_back(static_cast<char>((value >> (8 * i)) & 0xff));
}

uint64_t ReadLe(const char* data, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i)
    v |= static_cast<uint64_t>(static_cast<unsigned char>(data[i])) << (8 * i);
  return v;
}

uint32_t Crc32(std::string_view bytes) {
  uLong crc = crc32(0L, Z_NULL, 0);
  // zlib takes uInt lengths: feed large payloads in pieces.
  size_t done = 0;
  while (done < bytes.size()) {
    const size_t n = std::min<size_t>(bytes.size() - done, 1u << 30);
    crc = crc32(crc, reinterpret_cast<const Bytef*>(bytes.data() + done), static_cast<uInt>(n));
    done += n;
  }
  return static_cast<uint32_t>(crc);
}

void AppendCrcRecord(std::string_view payload, std::string* out) {
  AppendLe(payload.size(), 8, out);
  AppendLe(Crc32(payload), 4, out);
  out->append(payload);
}

MagicMatch MatchMagic(std::string_view data, std::string_view magic) {
  if (data.size() >= magic.size())
    return data.substr(0, magic.size()) == magic ? MagicMatch::kYes : MagicMatch::kNo;
  return !data.empty() && magic.substr(0, data.size()) == data ? MagicMatch::kTruncated
                                                               : MagicMatch::kNo;
}

Result<std::string> ReadWholeFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::Error(path + ": cannot open");
  std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return Status::Error(path + ": cannot read");
  return data;
}

Status WriteAll(int fd, std::string_view bytes, const std::string& path) {
  size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return Status::Error("cannot write " + path + ": " + Errno());
    written += static_cast<size_t>(n);
  }
  return Status::Ok();
}

Result<AtomicFile> AtomicFile::Create(const std::string& path) {
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return Status::Error("cannot create " + tmp + ": " + Errno());
  return AtomicFile(path, fd);
}

AtomicFile::AtomicFile(AtomicFile&& other) noexcept
    : path_(std::move(other.path_)), tmp_(std::move(other.tmp_)), fd_(other.fd_) {
  other.fd_ = -1;
}

AtomicFile::~AtomicFile() {
  if (fd_ < 0) return;
  ::close(fd_);
  ::unlink(tmp_.c_str());
}

Status AtomicFile::Commit() {
  CHECK_GE(fd_, 0) << "AtomicFile::Commit twice";
  const bool synced = ::fsync(fd_) == 0;
  const std::string why = synced ? "" : Errno();
  ::close(fd_);
  fd_ = -1;
  if (!synced) {
    ::unlink(tmp_.c_str());
    return Status::Error("cannot sync " + tmp_ + ": " + why);
  }
  if (::rename(tmp_.c_str(), path_.c_str()) != 0) {
    const std::string failed = Errno();
    ::unlink(tmp_.c_str());
    return Status::Error("cannot rename " + tmp_ + " to " + path_ + ": " + failed);
  }
  return SyncDirectoryOf(path_);
}

Status WriteFileAtomically(const std::string& path, std::string_view bytes) {
  auto file = AtomicFile::Create(path);
  if (!file.ok()) return file.status();
  DSLAM_RETURN_IF_ERROR(file->Write(bytes));
  return file->Commit();
}

Status TruncateDurably(const std::string& path, uint64_t size) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) return Status::Error("cannot open " + path + ": " + Errno());
  const bool ok = ::ftruncate(fd, static_cast<off_t>(size)) == 0 && ::fsync(fd) == 0;
  const std::string why = ok ? "" : Errno();
  ::close(fd);
  return ok ? Status::Ok() : Status::Error("cannot truncate " + path + ": " + why);
}

}  // namespace dslam::common
