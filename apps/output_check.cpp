// matgraph — apps/output_check.cpp
#include "apps/output_check.h"

#include <filesystem>
#include <system_error>

#include <unistd.h>

#include "render/image_file.h"

namespace matgraph::cli {

namespace fs = std::filesystem;

namespace {

fs::path normal_form(const std::string& p) {
    std::error_code ec;
    fs::path abs = fs::absolute(p, ec).lexically_normal();
    if (abs.filename().empty()) abs = abs.parent_path();  // "out/" and "out" are one path
    const fs::path canon = fs::weakly_canonical(abs, ec);
    return ec ? abs : canon;
}

// The folder the output lands in must exist, or its nearest existing ancestor must be a folder we may
// create entries in.
bool folder_ready(const PlannedOutput& o, std::string& error) {
    std::error_code ec;
    fs::path dir = normal_form(o.path).parent_path();
    while (!dir.empty() && !fs::exists(dir, ec)) {
        if (dir == dir.parent_path()) break;
        dir = dir.parent_path();
    }
    if (!fs::is_directory(dir, ec))
        return (error = o.flag + " '" + o.path + "': '" + dir.string() + "' is not a folder"), false;
    if (::access(dir.c_str(), W_OK | X_OK) != 0)
        return (error = o.flag + " '" + o.path + "': the folder '" + dir.string() + "' is not writable"), false;
    return true;
}

}  // namespace

bool check_outputs(const std::vector<PlannedOutput>& outputs, const std::vector<std::string>& inputs,
                   std::string& error) {
    std::error_code ec;
    for (size_t k = 0; k < outputs.size(); ++k) {
        const PlannedOutput& o = outputs[k];
        if (o.path.empty()) return (error = o.flag + ": empty output path"), false;
        if (!folder_ready(o, error)) return false;
        const fs::path p = normal_form(o.path);
        if (o.kind == PlannedOutput::Kind::folder) {
            if (fs::exists(p, ec) && !fs::is_directory(p, ec))
                return (error = o.flag + " '" + o.path + "': exists and is not a folder"), false;
        } else if (fs::is_directory(p, ec)) {
            return (error = o.flag + " '" + o.path + "': is a folder, expected a file name"), false;
        }
        if (o.kind == PlannedOutput::Kind::image && !render::image_extension_writable(o.path)) {
            const std::string ext = fs::path(o.path).extension().string();
            return (error = o.flag + " '" + o.path + "': unknown image extension '" + ext +
                            "' (use .png, .exr, .tif or .jpg)"),
                   false;
        }
        for (size_t j = 0; j < k; ++j)
            if (normal_form(outputs[j].path) == p)
                return (error = o.flag + " '" + o.path + "' is the same file as " + outputs[j].flag +
                                ": each output needs its own path"),
                       false;
        for (const std::string& in : inputs)
            if (!in.empty() && normal_form(in) == p)
                return (error = o.flag + " '" + o.path + "' is the input '" + in + "': it would be overwritten"),
                       false;
    }
    return true;
}

}  // namespace matgraph::cli
