// What every dslam file format shares (wire/keyframe_file, wire/map_file and its journal,
// mnode/state/state_store): little-endian integers in headers and records, an 8-byte magic,
// whole-file reads, and durable writes. A file written with AtomicFile is, after a crash or
// power loss, either the old one or the new one complete: the bytes go to PATH.tmp, which is
// fsync'ed and renamed over PATH, and the directory is synced so the rename lasts too.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "common/core/status.h"

namespace dslam::common {

void AppendLe(uint64_t value, int bytes, std::string* out);
uint64_t ReadLe(const char* data, int bytes);

// How `data` begins compared with `magic`.
enum class MagicMatch {
  kYes,        // it starts with the magic
  kTruncated,  // shorter than the magic, and what there is matches it
  kNo,
};
MagicMatch MatchMagic(std::string_view data, std::string_view magic);

// CRC-32 (zlib's) of `bytes`: tells a record whose last bytes never reached the disk, or
// were damaged there, from a complete one.
uint32_t Crc32(std::string_view bytes);

// One record of a file of records (wire/map_file and its journal, mnode/state's
// overlaps.bin): uint64 LE payload size, uint32 LE CRC-32 of the payload, the payload.
inline constexpr size_t kCrcRecordHeaderBytes = 8 + 4;
void AppendCrcRecord(std::string_view payload, std::string* out);

// The whole file at `path`.
Result<std::string> ReadWholeFile(const std::string& path);

// Writes `bytes` to `fd` in full (EINTR and short writes retried); `path` names the file in
// the error.
Status WriteAll(int fd, std::string_view bytes, const std::string& path);

// Writes PATH.tmp; Commit() makes it PATH durably (see above). Not committed, the
// destructor removes PATH.tmp and PATH is untouched.
class AtomicFile {
 public:
  static Result<AtomicFile> Create(const std::string& path);
  AtomicFile(AtomicFile&& other) noexcept;
  AtomicFile& operator=(AtomicFile&&) = delete;
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  ~AtomicFile();

  Status Write(std::string_view bytes) { return WriteAll(fd_, bytes, tmp_); }
  Status Commit();

 private:
  AtomicFile(std::string path, int fd) : path_(std::move(path)), tmp_(path_ + ".tmp"), fd_(fd) {}
  std::string path_, tmp_;
  int fd_ = -1;  // -1: committed or moved from
};

// AtomicFile in one call.
Status WriteFileAtomically(const std::string& path, std::string_view bytes);

// Shortens the file at `path` to `size` bytes and syncs it.
Status TruncateDurably(const std::string& path, uint64_t size);

}  // namespace dslam::common
