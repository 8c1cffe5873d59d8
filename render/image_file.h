// matgraph — render/image_file.h
// Every image file matgraph writes goes through here: OIIO encodes into memory, core::write_file_atomic puts
// the bytes on disk (temporary sibling, checked writes, fsync, rename), so a full disk is an error, never a
// truncated file, and the previous file survives.
#pragma once

#include <filesystem>
#include <string>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imageio.h>

namespace matgraph::render {

/// Writes `pixels` (laid out as `spec`'s width x height x nchannels values of `pixel_type`) to `file`,
/// stored as `spec.format`; the extension picks the format. False with `error` naming `file` and the reason
/// (no format for the extension, encoder error, or the OS's reason such as "No space left on device");
/// on failure an existing `file` is left byte-identical.
bool write_image_file(const std::filesystem::path& file, const OIIO::ImageSpec& spec, OIIO::TypeDesc pixel_type,
                      const void* pixels, std::string& error);

/// The same for an ImageBuf, stored as `file_format` (e.g. UINT8, HALF), with `image`'s metadata.
bool write_image_file(const std::filesystem::path& file, const OIIO::ImageBuf& image, OIIO::TypeDesc file_format,
                      std::string& error);

/// Checks the header `spec` of `file` before its pixels are read (core::check_image_header: the pixel budget
/// MATGRAPH_MAX_PIXELS, at most 64 channels, data plausible for the file's size, every subimage's
/// dimensions). False with `error` naming `file`.
bool check_image_spec(const std::filesystem::path& file, const OIIO::ImageSpec& spec, std::string& error);

/// Reads only the header of `file` and checks it with check_image_spec (for readers that load through
/// OIIO::ImageBuf, which would allocate the declared size first).
bool check_image_file(const std::filesystem::path& file, std::string& error);

/// True when OIIO has a writer for `file`'s extension (checked before work starts, without writing).
bool image_extension_writable(const std::filesystem::path& file);

}  // namespace matgraph::render
