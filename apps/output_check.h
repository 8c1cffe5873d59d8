// matgraph — apps/output_check.h
// Outputs are checked before any work starts: a render that runs for minutes must not be thrown away
// because its -o names a missing folder, an unknown extension or the same file as another output.
#pragma once

#include <string>
#include <vector>

namespace matgraph::cli {

/// One output a command will write.
struct PlannedOutput {
    enum class Kind { image, folder, file };
    std::string flag;  ///< the option that named it ("-o", "--object"), for the message
    std::string path;
    Kind kind = Kind::image;
};

/// Checks every output before work starts: a path is given; its folder exists or can be created (the
/// nearest existing ancestor is a writable folder); an image's extension has an image writer; an image or
/// file is not an existing folder and a folder output is not an existing file; no two outputs, and no
/// output and input (`inputs`), are the same path. False with `error` naming the flag and the path.
bool check_outputs(const std::vector<PlannedOutput>& outputs, const std::vector<std::string>& inputs,
                   std::string& error);

}  // namespace matgraph::cli
