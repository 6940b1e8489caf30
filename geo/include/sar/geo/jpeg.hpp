// Whether a JPEG file holds its whole image. libjpeg only warns of a file cut short and fills the
// rest grey, which a detector would read as a frame. The file's segments are walked by their
// lengths (an EXIF thumbnail is inside one), each scan's coded data up to the next marker (in it a
// 0xFF byte is followed by 0x00 or a restart marker), until the end-of-image marker; what comes
// after it (trailers some cameras append) is not looked at.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace sar::geo {

/// @return whether the file starts as a JPEG (FF D8) and ends before its end-of-image marker.
/// A file that does not start as a JPEG is not "cut short" (a PNG named .jpg is the decoder's to
/// read); one over `max_bytes` is not read, and counts as cut short.
[[nodiscard]] inline bool jpeg_cut_short(const std::filesystem::path& file,
                                         std::uintmax_t max_bytes = 256u << 20) {
  std::ifstream in(file, std::ios::binary);
  char start[2] = {};
  if (!in.read(start, 2) || static_cast<unsigned char>(start[0]) != 0xFF ||
      static_cast<unsigned char>(start[1]) != 0xD8)
    return false;
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(file, ec);
  if (ec || size > max_bytes) return true;
  in.seekg(0);
  const std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto at = [&](std::size_t i) { return static_cast<unsigned char>(s[i]); };
  std::size_t i = 2;
  while (i + 1 < s.size()) {
    if (at(i) != 0xFF) return true;                     // not a marker where one must be: damaged
    while (i + 1 < s.size() && at(i + 1) == 0xFF) ++i;  // fill bytes
    if (i + 1 >= s.size()) return true;
    const unsigned char marker = at(i + 1);
    if (marker == 0xD9) return false;                            // end of image
    if ((marker >= 0xD0 && marker <= 0xD7) || marker == 0x01) {  // standalone markers
      i += 2;
      continue;
    }
    if (i + 3 >= s.size()) return true;
    const std::size_t length = (static_cast<std::size_t>(at(i + 2)) << 8) | at(i + 3);
    if (length < 2 || i + 2 + length > s.size()) return true;
    i += 2 + length;
    if (marker != 0xDA) continue;
    // A scan's coded data: up to the next marker that is not a stuffed 0x00 or a restart.
    while (i + 1 < s.size() &&
           !(at(i) == 0xFF && at(i + 1) != 0x00 && !(at(i + 1) >= 0xD0 && at(i + 1) <= 0xD7)))
      ++i;
  }
  return true;
}

/// @return whether the file name says JPEG (.jpg or .jpeg, any case).
[[nodiscard]] inline bool named_jpeg(const std::filesystem::path& file) {
  std::string ext = file.extension().string();
  for (char& c : ext) c = static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
  return ext == ".jpg" || ext == ".jpeg";
}

}  // namespace sar::geo
