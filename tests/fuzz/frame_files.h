#pragma once

// The head of a localize_fuzz or frame_input_fuzz input: one or two image files, then the
// target's own parameters. FuzzedDataProvider takes bytes from the front and integers from the
// end, so an input is laid out as
//   [file A][file B][parameters][length of B, u32 LE (pairs only)][length of A, u32 LE][flags]
// and parameters that an input does not reach take their defaults. tests/fuzz/fuzz_seeds.cc
// writes seeds in this layout.
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <fuzzer/FuzzedDataProvider.h>

// libFuzzer's own mutation of `size` bytes at `data` (to at most `max_size`).
extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);

namespace pallet::fuzz {

// Flag bits.
constexpr uint8_t kLongSide = 1;     // the long side of the pallet (localize)
constexpr uint8_t kSideBySide = 2;   // file A is a side-by-side frame, there is no file B
constexpr uint8_t kRigMismatch = 4;  // the rig does not fit the frames (frame_input)

struct FrameFiles {
  uint8_t flags = 0;
  std::vector<uint8_t> first;
  std::vector<uint8_t> second;
};

inline FrameFiles ConsumeFrameFiles(FuzzedDataProvider& input) {
  FrameFiles files;
  files.flags = input.ConsumeIntegral<uint8_t>();
  const size_t first_bytes = input.ConsumeIntegral<uint32_t>();
  const size_t second_bytes = (files.flags & kSideBySide) ? 0 : input.ConsumeIntegral<uint32_t>();
  files.first = input.ConsumeBytes<uint8_t>(first_bytes);
  files.second = input.ConsumeBytes<uint8_t>(second_bytes);
  return files;
}

// The input ConsumeFrameFiles reads `files` from, with `parameters` after the files.
inline std::string PackFrameFiles(const FrameFiles& files, const std::string& parameters) {
  auto u32 = [](size_t value) {
    std::string bytes;
    for (int i = 0; i < 4; ++i) bytes += static_cast<char>((value >> (8 * i)) & 0xff);
    return bytes;
  };
  std::string packed(files.first.begin(), files.first.end());
  packed.append(files.second.begin(), files.second.end());
  packed += parameters;
  if (!(files.flags & kSideBySide)) packed += u32(files.second.size());
  packed += u32(files.first.size());
  packed += static_cast<char>(files.flags);
  return packed;
}

// A target's custom mutator: every other mutation changes only the parameters between the files
// and the lengths (keeping both), since the files are nearly all of an input's bytes and most
// mutations of them give frames that do not decode; the others mutate the whole input.
inline size_t MutateFrameInput(uint8_t* data, size_t size, size_t max_size, unsigned int seed) {
  if (seed % 2 == 0 || size < 5) return LLVMFuzzerMutate(data, size, max_size);
  const bool side_by_side = (data[size - 1] & kSideBySide) != 0;
  const size_t trailer = side_by_side ? 5 : 9;
  auto u32_at = [data](size_t at) {
    return static_cast<size_t>(data[at]) | static_cast<size_t>(data[at + 1]) << 8 |
           static_cast<size_t>(data[at + 2]) << 16 | static_cast<size_t>(data[at + 3]) << 24;
  };
  if (size < trailer) return LLVMFuzzerMutate(data, size, max_size);
  const size_t files = u32_at(size - 5) + (side_by_side ? 0 : u32_at(size - 9));
  if (files > size - trailer) return LLVMFuzzerMutate(data, size, max_size);
  const size_t parameters = size - trailer - files;
  if (parameters == 0 && size == max_size) return LLVMFuzzerMutate(data, size, max_size);
  uint8_t kept[9];
  std::memcpy(kept, data + size - trailer, trailer);
  size_t mutated = 0;
  if (parameters == 0) {
    data[files] = static_cast<uint8_t>(seed >> 8);  // a first parameter byte
    mutated = 1;
  } else {
    mutated = LLVMFuzzerMutate(data + files, parameters, max_size - trailer - files);
  }
  std::memcpy(data + files + mutated, kept, trailer);
  return files + mutated + trailer;
}

}  // namespace pallet::fuzz
