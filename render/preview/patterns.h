// matgraph — render/preview/patterns.h
// Procedural source maps for the paper's effect samples: text written into a map (Fig. 10, 12) and
// spray-like dots (the sparkle map of Fig. 15). Deterministic; float images, row 0 on top.
#pragma once

#include <cstdint>
#include <string>

#include <OpenImageIO/imagebuf.h>

namespace matgraph::render {

struct TextMaskOptions {
    int width = 256, height = 256;
    std::string text = "Hello";
    int font_size = 80;            ///< pixels (block-letter fallback: cell height)
    float centre_x = 0.5f, centre_y = 0.5f;  ///< text centre, fractions of width/height from the top-left
    std::string font = "DejaVuSans-Bold";   ///< OIIO font name; block letters when it cannot be loaded
    bool force_block_letters = false;
};

/// A 1-channel mask: 1 inside the text, 0 outside (anti-aliased edges when a font renders it). `how` says
/// whether a font or the built-in block letters drew it.
bool text_mask(const TextMaskOptions& o, OIIO::ImageBuf& out, std::string& how, std::string& error);

struct SprayOptions {
    int width = 256, height = 256;
    int count = 300;               ///< number of dots
    float radius_min = 0.8f, radius_max = 2.5f;  ///< pixels
    uint32_t seed = 1;
    bool wrap = true;              ///< dots wrap across the borders (tileable)
};

/// Spray-like dots: `mask` (1 channel, soft-edged dots in 0..1) and `rotation` (3 channels: each dot a
/// random fully saturated hue, i.e. a random rotation angle; black = achromatic = rotation 0 elsewhere).
bool spray_dots(const SprayOptions& o, OIIO::ImageBuf& mask, OIIO::ImageBuf& rotation, std::string& error);

struct CellOptions {
    int width = 256, height = 256;
    int cells = 12;                ///< feature points per side (Worley cells), tileable
    float roundness = 0.6f;        ///< 0 = sharp cell ridges, 1 = rounded pebbles
    float grain = 0.15f;           ///< fine value noise added to the height
    float color[3] = {0.55f, 0.42f, 0.30f};  ///< linear base colour (beige leather by default)
    float color_variation = 0.35f; ///< how much darker the grooves are
    uint32_t seed = 1;
};

/// A tileable cell relief (leather grain, pebbles): `height` (1 channel, 0..1, cells high, grooves low) and
/// `color` (3 channels, the base colour darkened in the grooves).
bool cell_pattern(const CellOptions& o, OIIO::ImageBuf& height, OIIO::ImageBuf& color, std::string& error);

}  // namespace matgraph::render
