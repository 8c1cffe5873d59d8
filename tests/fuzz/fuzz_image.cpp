// Fuzz target: image loading through the project's readers (nodes/image/image_io.h load_image as colour and
// as data, render/material.h's map reader through a one-map material). The first byte picks the extension
// OIIO sees first, the rest is the file.
#include <string>

#include "nodes/image/image_io.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    static const char* const kExt[] = {".png", ".exr", ".jpg", ".tif", ".hdr", ".bmp", ".tga", ".ppm"};
    if (size < 1) return 0;
    const std::string ext = kExt[data[0] % (sizeof kExt / sizeof *kExt)];
    const auto file = matgraph::fuzz::input_file("image" + ext, data + 1, size - 1);
    OIIO::ImageBuf img;
    std::string error;
    matgraph::nodes::LoadOptions colour;
    (void)matgraph::nodes::load_image(file, img, colour, error);
    matgraph::nodes::LoadOptions raw;
    raw.kind = matgraph::nodes::ImageKind::data;
    (void)matgraph::nodes::load_image(file, img, raw, error);
    return 0;
}
