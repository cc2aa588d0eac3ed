// Shared by the libFuzzer harnesses (scripts/whereami fuzz, docs/fuzzing.md): a scratch folder of
// the process's own for the parsers that read files, and the split of one input into parts.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <string>
#include <string_view>

namespace whereami::fuzz {

/// A folder under /dev/shm (or TMPDIR) made once per process.
inline const std::string& scratchDir() {
  static const std::string dir = [] {
    const char* base = std::getenv("WHEREAMI_FUZZ_SCRATCH");
    std::string d = std::string(base ? base : "/dev/shm") + "/whereami_fuzz_" +
                    std::to_string(static_cast<long>(getpid()));
    const std::string cmd = "mkdir -p '" + d + "'";
    if (std::system(cmd.c_str()) != 0) std::abort();
    return d;
  }();
  return dir;
}

inline std::string writeFile(const std::string& name, std::string_view bytes) {
  const std::string path = scratchDir() + "/" + name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return path;
}

/// The input before and after the first occurrence of `separator` (all of it is the first part
/// when there is none).
inline std::pair<std::string_view, std::string_view> split(const uint8_t* data, std::size_t size,
                                                           std::string_view separator) {
  const std::string_view all(reinterpret_cast<const char*>(data), size);
  const std::size_t at = all.find(separator);
  if (at == std::string_view::npos) return {all, {}};
  return {all.substr(0, at), all.substr(at + separator.size())};
}

/// A tiny valid map (4 x 3 cells) any harness can stand a world on.
inline std::string writeTinyMap() {
  // P5 PGM: white free, black occupied.
  std::string pgm = "P5\n4 3\n255\n";
  const unsigned char px[12] = {255, 255, 0, 255, 255, 205, 255, 255, 0, 255, 255, 255};
  pgm.append(reinterpret_cast<const char*>(px), sizeof(px));
  writeFile("tiny.pgm", pgm);
  return writeFile("tiny.yaml",
                   "image: tiny.pgm\nresolution: 0.5\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
                   "occupied_thresh: 0.65\nfree_thresh: 0.196\n");
}

}  // namespace whereami::fuzz
