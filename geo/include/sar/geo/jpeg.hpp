// Whether a JPEG file holds its whole image. libjpeg only warns of a file cut short and fills the
// rest grey, which a detector would read as a frame. Within the coded data a 0xFF byte is always
// followed by 0x00, so an end-of-image marker (FF D9) after the last start-of-scan (FF DA) says
// the image is whole; trailers some cameras append come after it.
#pragma once

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace sar::geo {

/// @return whether the file ends its last scan with an end-of-image marker (false for a file that
/// cannot be read). Reads the whole file: for images, tens of MB at most.
[[nodiscard]] inline bool jpeg_is_whole(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return false;
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t scan = bytes.rfind("\xFF\xDA");
  return scan != std::string::npos && bytes.find("\xFF\xD9", scan) != std::string::npos;
}

/// @return whether the file name says JPEG (.jpg or .jpeg, any case).
[[nodiscard]] inline bool named_jpeg(const std::filesystem::path& file) {
  std::string ext = file.extension().string();
  for (char& c : ext) c = static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
  return ext == ".jpg" || ext == ".jpeg";
}

}  // namespace sar::geo
