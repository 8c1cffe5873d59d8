#include "graph/registry.h"

#include "graph/document.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include <dlfcn.h>

namespace matgraph {

Registry& Registry::global() {
    static Registry instance;
    return instance;
}

void Registry::add(NodeDecl decl) {
    if (decl.type_name.empty()) throw std::logic_error("node declaration without a type name");
    if (!decl.kernel && !decl.subgraph)
        throw std::logic_error("node '" + decl.type_name + "' declared without a kernel");
    for (const auto& p : decl.params) {
        const std::string why = check_param_value(p, p.default_value);
        if (!why.empty())
            throw std::logic_error("node '" + decl.type_name + "' parameter '" + p.name + "': default " + why);
    }
    std::lock_guard lock(mutex_);
    if (decls_.count(decl.type_name))
        throw std::logic_error("node type '" + decl.type_name + "' registered twice");
    auto name = decl.type_name;
    decls_[name] = std::make_unique<NodeDecl>(std::move(decl));
}

const NodeDecl* Registry::find(const std::string& type_name) const {
    std::lock_guard lock(mutex_);
    auto it = decls_.find(type_name);
    return it == decls_.end() ? nullptr : it->second.get();
}

std::vector<std::string> Registry::type_names() const {
    std::lock_guard lock(mutex_);
    std::vector<std::string> out;
    for (const auto& [name, d] : decls_) out.push_back(name);
    return out;
}

bool Registry::load_plugins(const std::string& search_path, std::vector<std::string>& errors) {
    namespace fs = std::filesystem;
    bool ok = true;
    std::stringstream dirs(search_path);
    std::string dir;
    while (std::getline(dirs, dir, ':')) {
        if (dir.empty()) continue;
        std::error_code ec;
        if (!fs::is_directory(dir, ec)) {
            errors.push_back("MATGRAPH_PLUGIN_PATH: '" + dir + "' is not a folder");
            ok = false;
            continue;
        }
        std::vector<fs::path> files, graphs;
        for (const auto& entry : fs::directory_iterator(dir, ec)) {
            const std::string name = entry.path().filename().string();
            if (entry.path().extension() == ".so") files.push_back(entry.path());
            else if (name.size() > 11 && name.ends_with(".graph.json")) graphs.push_back(entry.path());
        }
        std::sort(files.begin(), files.end());  // load order must not depend on the file system
        std::sort(graphs.begin(), graphs.end());

        for (const auto& file : files) {
            const std::string canonical = fs::weakly_canonical(file, ec).string();
            {
                std::lock_guard lock(mutex_);
                if (std::find(loaded_plugins_.begin(), loaded_plugins_.end(), canonical) != loaded_plugins_.end())
                    continue;
            }
            void* handle = dlopen(canonical.c_str(), RTLD_NOW | RTLD_LOCAL);
            if (!handle) {
                errors.push_back("plug-in '" + file.string() + "': " + dlerror());
                ok = false;
                continue;
            }
            using Entry = void (*)(Registry&);
            auto entry = reinterpret_cast<Entry>(dlsym(handle, "matgraph_register_plugin"));
            if (!entry) {
                errors.push_back("plug-in '" + file.string() + "': no symbol matgraph_register_plugin");
                dlclose(handle);
                ok = false;
                continue;
            }
            try {
                entry(*this);
            } catch (const std::exception& e) {
                errors.push_back("plug-in '" + file.string() + "': " + e.what());
                ok = false;
            }
            // Plug-ins stay loaded for the life of the process: their kernels are referenced by the registry.
            std::lock_guard lock(mutex_);
            loaded_plugins_.push_back(canonical);
        }
        // Graph files after the libraries: a sub-graph may use nodes a plug-in adds.
        for (const auto& g : graphs) ok = load_graph_node(g, errors) && ok;
    }
    return ok;
}

bool Registry::load_graph_node(const std::filesystem::path& file, std::vector<std::string>& errors) {
    std::error_code ec;
    const std::string canonical = std::filesystem::weakly_canonical(file, ec).string();
    {
        std::lock_guard lock(mutex_);
        if (std::find(loaded_plugins_.begin(), loaded_plugins_.end(), canonical) != loaded_plugins_.end()) return true;
        loaded_plugins_.push_back(canonical);
    }
    std::string name = file.filename().string();
    name = name.substr(0, name.size() - std::string(".graph.json").size());
    std::shared_ptr<const NodeDecl> decl;
    std::string error;
    if (!load_subgraph_decl(file, name, decl, error, *this)) {
        errors.push_back("graph node '" + file.string() + "': " + error);
        return false;
    }
    if (find(name)) {
        errors.push_back("graph node '" + file.string() + "': node type '" + name + "' already exists");
        return false;
    }
    add(*decl);
    return true;
}

bool Registry::load_plugins_from_env(std::vector<std::string>& errors) {
    const char* path = std::getenv("MATGRAPH_PLUGIN_PATH");
    if (!path || !*path) return true;
    return load_plugins(path, errors);
}

}  // namespace matgraph
