// matgraph — nodes/interchange/texture_roles.h
// Which map of a PBR texture set a file is, from its name (the conventions of texture libraries and
// painting tools: "brick_BaseColor.png", "rock-nrm-dx.tga", "metal_Roughness.exr", ...).
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace matgraph::nodes {

/// The roles, in the order `import` reports them. "gloss" (gloss, glossiness, smoothness) is roughness
/// inverted.
const std::vector<std::string>& texture_roles();

/// The role of one file name ("" when none): the stem, lower-cased, is split at every non-alphanumeric
/// character; tokens are tried from the last (suffixes name the role) to the first, each alone and joined
/// with the next ("base" + "color"). `variant` gets "opengl" / "directx" for a normal map whose name says so
/// ("gl", "ogl", "opengl", "dx", "directx" tokens or "normalgl"-style suffixes), otherwise "".
std::string role_of_filename(const std::filesystem::path& file, std::string& variant);

/// Roles found for a list of files.
struct RoleAssignment {
    std::map<std::string, std::filesystem::path> files;  ///< role -> file
    std::map<std::string, std::string> variants;           ///< role -> name variant (normal: opengl/directx)
    std::vector<std::filesystem::path> unmatched;          ///< image files with no role
    std::vector<std::string> notes;                        ///< e.g. two files for one role: which was kept
};

/// True for the extensions import reads: png, jpg/jpeg, tga, tif/tiff, exr, bmp, hdr (any case).
bool is_image_file(const std::filesystem::path& file);

/// Assigns roles to `files` (images only; others are ignored). When two files claim one role the first in
/// name order is kept and a note says so. `overrides` (role -> file, from --map) win; an unknown role there
/// is an error naming it.
bool assign_roles(const std::vector<std::filesystem::path>& files,
                  const std::map<std::string, std::filesystem::path>& overrides, RoleAssignment& out,
                  std::string& error);

}  // namespace matgraph::nodes
