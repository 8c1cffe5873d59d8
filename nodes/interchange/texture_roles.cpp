#include "nodes/interchange/texture_roles.h"

#include <algorithm>
#include <cctype>

namespace matgraph::nodes {
namespace {

// Name tokens (lower case) -> role. Compounds ("basecolor", "normalgl") sit beside their parts.
const std::map<std::string, std::string>& keywords() {
    static const std::map<std::string, std::string> k = {
        {"albedo", "albedo"},       {"basecolor", "albedo"},    {"basecolour", "albedo"}, {"diffuse", "albedo"},
        {"diff", "albedo"},         {"color", "albedo"},        {"colour", "albedo"},     {"col", "albedo"},
        {"normal", "normal"},       {"normals", "normal"},      {"nrm", "normal"},        {"nor", "normal"},
        {"norm", "normal"},         {"normalgl", "normal"},     {"normaldx", "normal"},   {"nrmgl", "normal"},
        {"nrmdx", "normal"},        {"height", "height"},       {"heightmap", "height"},  {"displacement", "height"},
        {"disp", "height"},         {"displace", "height"},     {"bump", "height"},       {"roughness", "roughness"},
        {"rough", "roughness"},     {"rgh", "roughness"},       {"gloss", "gloss"},       {"glossiness", "gloss"},
        {"smoothness", "gloss"},    {"smooth", "gloss"},        {"metallic", "metallic"}, {"metalness", "metallic"},
        {"metal", "metallic"},      {"ao", "ao"},               {"occlusion", "ao"},      {"ambientocclusion", "ao"},
        {"specular", "specular"},   {"spec", "specular"},
    };
    return k;
}

std::vector<std::string> tokens_of(const std::filesystem::path& file) {
    std::string stem = file.stem().string();
    std::vector<std::string> out;
    std::string cur;
    for (char c : stem) {
        if (std::isalnum(static_cast<unsigned char>(c))) {
            cur += char(std::tolower(static_cast<unsigned char>(c)));
        } else if (!cur.empty()) {
            out.push_back(cur);
            cur.clear();
        }
    }
    if (!cur.empty()) out.push_back(cur);
    return out;
}

std::string variant_of(const std::vector<std::string>& tokens) {
    for (const auto& t : tokens) {
        if (t == "gl" || t == "ogl" || t == "opengl" || (t.size() > 2 && t.ends_with("gl") && keywords().count(t)))
            return "opengl";
        if (t == "dx" || t == "directx" || (t.size() > 2 && t.ends_with("dx") && keywords().count(t)))
            return "directx";
    }
    return "";
}

}  // namespace

const std::vector<std::string>& texture_roles() {
    static const std::vector<std::string> r = {"albedo", "normal", "height", "roughness", "gloss",
                                               "metallic", "ao", "specular"};
    return r;
}

std::string role_of_filename(const std::filesystem::path& file, std::string& variant) {
    const auto tokens = tokens_of(file);
    variant.clear();
    const auto& k = keywords();
    for (size_t n = tokens.size(); n-- > 0;) {
        if (n + 1 < tokens.size()) {
            auto it = k.find(tokens[n] + tokens[n + 1]);
            if (it != k.end()) {
                if (it->second == "normal") variant = variant_of(tokens);
                return it->second;
            }
        }
        auto it = k.find(tokens[n]);
        if (it != k.end()) {
            if (it->second == "normal") variant = variant_of(tokens);
            return it->second;
        }
    }
    return "";
}

bool is_image_file(const std::filesystem::path& file) {
    std::string ext = file.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    for (const char* e : {".png", ".jpg", ".jpeg", ".tga", ".tif", ".tiff", ".exr", ".bmp", ".hdr"})
        if (ext == e) return true;
    return false;
}

bool assign_roles(const std::vector<std::filesystem::path>& files,
                  const std::map<std::string, std::filesystem::path>& overrides, RoleAssignment& out,
                  std::string& error) {
    out = {};
    const auto& roles = texture_roles();
    for (const auto& [role, file] : overrides) {
        if (std::find(roles.begin(), roles.end(), role) == roles.end()) {
            std::string list;
            for (const auto& r : roles) list += (list.empty() ? "" : ", ") + r;
            error = "--map " + role + "=" + file.string() + ": unknown role '" + role + "' (roles: " + list + ")";
            return false;
        }
    }
    std::vector<std::filesystem::path> sorted = files;
    std::sort(sorted.begin(), sorted.end());
    for (const auto& f : sorted) {
        if (!is_image_file(f)) continue;
        bool overridden = false;
        for (const auto& [role, file] : overrides) overridden = overridden || file == f;
        if (overridden) continue;
        std::string variant;
        const std::string role = role_of_filename(f, variant);
        if (role.empty() || overrides.count(role)) {
            if (role.empty()) out.unmatched.push_back(f);
            continue;
        }
        if (out.files.count(role)) {
            out.notes.push_back(role + ": kept " + out.files[role].filename().string() + ", ignored " +
                                f.filename().string());
            continue;
        }
        out.files[role] = f;
        if (!variant.empty()) out.variants[role] = variant;
    }
    for (const auto& [role, file] : overrides) {
        out.files[role] = file;
        std::string variant;
        role_of_filename(file, variant);
        if (role == "normal" && !variant.empty()) out.variants[role] = variant;
    }
    return true;
}

}  // namespace matgraph::nodes
