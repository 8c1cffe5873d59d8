// matgraph — studio/server/session.cpp
#include "studio/server/session.h"

#include <poll.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <set>

#include "core/atomic_file.h"
#include "core/json_strict.h"
#include "core/watch.h"
#include "graph/registry.h"
#include "render/shading.h"
#include "studio/server/frame_png.h"

namespace matgraph::studio {
namespace fs = std::filesystem;
using json = nlohmann::json;

int64_t now_ns() {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return int64_t(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

json FrameStages::to_json() const {
    return {{"event_ns", event}, {"decoded_ns", decoded}, {"rebuilt_ns", rebuilt}, {"rendered_ns", rendered},
            {"encoded_ns", encoded}};
}

namespace {

// material.json's scalars are the studio's "material" node; material_assemble owns their declarations.
const char* const kMaterialParams[] = {"depth", "specular_scale", "tiling_u", "tiling_v"};

NodeDecl make_material_decl() {
    NodeDecl d("material", "studio", "the material folder's scalars (material.json)");
    if (const NodeDecl* a = Registry::global().find("material_assemble"))
        for (const char* name : kMaterialParams)
            if (const ParamDecl* p = a->find_param(name)) d.params.push_back(*p);
    return d;
}

NodeDecl make_preview_decl() {
    NodeDecl d("preview", "studio", "how the object preview is drawn");
    d.param_enum("shape", "sphere", {"sphere", "plane"}, "object under the light")
        .param_enum("meso", "pom", {"pom", "normal", "flat"},
                    "meso-geometry: parallax occlusion + shadow, normal mapping, or none")
        .param_float("intensity", 3.14159265, 0.0, 100.0, "light intensity (pi shows white Lambertian as 1)")
        .param_bool("self_shadow", true, "POM soft self-shadowing");
    return d;
}

json defaults_of(const NodeDecl& d) {
    json j = json::object();
    for (const auto& p : d.params) j[p.name] = p.default_value;
    return j;
}

// Applies the studio's parameters to a copy of the material on disk and to the preview settings.
void apply_params(const json& params, render::Material& m, render::PreviewOptions& shading,
                  render::ObjectPreviewOptions& object) {
    // A served graph sets the material's scalars itself: there is no "material" node then.
    if (params.contains("material")) {
        const json& mp = params["material"];
        m.depth = mp.value("depth", double(m.depth));
        m.specular_scale = mp.value("specular_scale", double(m.specular_scale));
        m.tiling_u = mp.value("tiling_u", double(m.tiling_u));
        m.tiling_v = mp.value("tiling_v", double(m.tiling_v));
    }
    const json& pp = params["preview"];
    render::parse_preview_shape(pp.value("shape", std::string("sphere")), object.shape);
    render::parse_meso_mode(pp.value("meso", std::string("pom")), shading.meso.mode);
    shading.light_intensity = pp.value("intensity", 3.14159265);
    shading.meso.self_shadow = pp.value("self_shadow", true);
}

// Makes `watchers` (and their poll entries) watch exactly the folders `want`, keeping the watches of
// folders still wanted. A folder that cannot be watched is left out, with the message in `error`.
void watch_exactly(const std::vector<fs::path>& want, std::vector<fs::path>& folders,
                   std::vector<std::unique_ptr<FolderWatcher>>& watchers, std::vector<pollfd>& fds,
                   std::string& error) {
    std::vector<fs::path> kept_folders;
    std::vector<std::unique_ptr<FolderWatcher>> kept;
    for (const auto& f : want) {
        auto it = std::find(folders.begin(), folders.end(), f);
        std::unique_ptr<FolderWatcher> w;
        if (it != folders.end()) {
            w = std::move(watchers[size_t(it - folders.begin())]);
        } else {
            w = std::make_unique<FolderWatcher>();
            if (!w->open(f, error)) continue;
        }
        kept.push_back(std::move(w));
        kept_folders.push_back(f);
    }
    folders = std::move(kept_folders);
    watchers = std::move(kept);
    fds.clear();
    for (const auto& w : watchers) fds.push_back({w->fd(), POLLIN, 0});
}

}  // namespace

const std::vector<NodeDecl>& studio_node_decls() {
    static const std::vector<NodeDecl> decls{make_material_decl(), make_preview_decl()};
    return decls;
}

Session::~Session() { stop(); }

bool Session::start(const SessionOptions& o, std::string& error) {
    opt_ = o;
    std::error_code ec;
    if (!o.graph_file.empty()) return start_graph(error);
    if (!fs::is_directory(o.material_dir, ec))
        return (error = "'" + o.material_dir.string() + "' is not a material folder"), false;
    params_ = json::object();
    for (const auto& d : studio_node_decls()) params_[d.type_name] = defaults_of(d);
    if (!load_from_disk(now_ns(), error)) return false;
    // The folder's own scalars are the starting values of the "material" node.
    params_["material"] = {{"depth", material_->depth}, {"specular_scale", material_->specular_scale},
                           {"tiling_u", material_->tiling_u}, {"tiling_v", material_->tiling_v}};
    start_threads();
    return true;
}

bool Session::start_graph(std::string& error) {
    auto g = std::make_unique<GraphSource>();
    if (!g->load(opt_.graph_file, error)) return false;
    uint64_t version = 0;
    const GraphDocument doc = g->snapshot(version);
    std::shared_ptr<const render::Material> m;
    if (!g->evaluate(doc, nullptr, m, error)) return (error = opt_.graph_file.string() + ": " + error), false;
    graph_ = std::move(g);
    evaluated_graph_ = version;
    material_ = std::move(m);
    ++material_version_;
    params_ = {{"preview", defaults_of(studio_node_decls()[1])}};
    request(true, true, now_ns(), 0);
    start_threads();
    return true;
}

void Session::start_threads() {
    stop_ = false;
    render_thread_ = std::thread([this] { render_loop(); });
    watch_thread_ = std::thread([this] { watch_loop(); });
}

void Session::stop() {
    {
        std::lock_guard<std::mutex> lk(mu_);
        stop_ = true;
    }
    work_cv_.notify_all();
    frame_cv_.notify_all();
    if (render_thread_.joinable()) render_thread_.join();
    if (watch_thread_.joinable()) watch_thread_.join();
}

bool Session::load_from_disk(int64_t event_ns, std::string& error) {
    auto m = std::make_shared<render::Material>();
    if (!render::load_material(opt_.material_dir, *m, error, &file_cache_)) return false;
    std::shared_ptr<const render::Material> previous;
    {
        std::lock_guard<std::mutex> lk(mu_);
        previous = material_;
    }
    // A save caught between two files can pair maps of different sizes: that is a torn state too.
    const auto problems = m->validate(previous.get());
    if (!problems.empty()) return (error = opt_.material_dir.string() + ": " + problems.front()), false;
    const int64_t decoded = now_ns();
    {
        std::lock_guard<std::mutex> lk(mu_);
        material_ = std::move(m);
        ++material_version_;
        load_error_.clear();
    }
    request(true, true, event_ns, decoded);
    return true;
}

void Session::request(bool sheet, bool object, int64_t event_ns, int64_t decoded_ns) {
    {
        std::lock_guard<std::mutex> lk(mu_);
        // Merged into the frame not yet started: the earliest cause is the one whose latency counts.
        if (!want_sheet_ && !want_object_) pending_ = {};
        if (pending_.event == 0 || (event_ns && event_ns < pending_.event)) pending_.event = event_ns;
        if (decoded_ns) pending_.decoded = decoded_ns;
        want_sheet_ |= sheet;
        want_object_ |= object;
        if (sheet) object_draft_ = false;  // an edit of the material: show it whole
    }
    work_cv_.notify_one();
}

void Session::render_loop() {
    std::shared_ptr<const render::ShadingMaterial> sm;
    uint64_t built_material = 0, built_params = 0;
    OIIO::ImageBuf sheet_img, object_img;
    std::shared_ptr<const std::string> sheet_png, object_png;
    uint64_t number = 0, sheet_number = 0, object_number = 0;
    bool object_draft = false;
    for (;;) {
        std::shared_ptr<const render::Material> mat;
        json params;
        bool do_sheet, do_object, draft;
        uint64_t mver, pver, inputs;
        float az, el;
        FrameStages st;
        {
            std::unique_lock<std::mutex> lk(mu_);
            work_cv_.wait(lk, [&] { return stop_ || want_sheet_ || want_object_; });
            if (stop_) return;
            mat = material_, params = params_, mver = material_version_, pver = params_version_;
            inputs = inputs_version_;
            az = azimuth_, el = elevation_;
            draft = object_draft_;
            do_sheet = want_sheet_ || !sheet_png, do_object = want_object_ || !object_png;
            want_sheet_ = want_object_ = false;
            st = pending_;
            pending_ = {};
        }
        if (graph_) {
            if (!refresh_graph_material(inputs, st.decoded)) continue;
            std::lock_guard<std::mutex> lk(mu_);
            mat = material_, mver = material_version_;
        }
        render::Material m = *mat;
        render::PreviewOptions shading;
        render::ObjectPreviewOptions object;
        apply_params(params, m, shading, object);
        object.size = draft ? std::max(64, opt_.object_size / 2) : opt_.object_size;
        object.light_azimuth_deg = az;
        object.light_elevation_deg = el;
        object.shading = shading;
        std::string err;
        if (!sm || mver != built_material || pver != built_params) {
            auto next = render::ShadingMaterial::rebuild(sm.get(), m, err);
            if (!next) {
                std::lock_guard<std::mutex> lk(mu_);
                load_error_ = err;
                continue;
            }
            sm = std::move(next);
            built_material = mver, built_params = pver;
            st.rebuilt = now_ns();
        }
        const int64_t t0 = now_ns();
        bool ok = true;
        if (do_sheet) ok = render::render_design_sheet(*sm, opt_.layout, sheet_img, err, shading);
        if (ok && do_object) ok = render::render_object_preview(*sm, object, object_img, err);
        st.rendered = now_ns();
        auto s_png = sheet_png, o_png = object_png;
        if (ok && do_sheet) {
            auto bytes = std::make_shared<std::string>();
            ok = encode_frame_png(sheet_img, *bytes, err, opt_.png_level);
            s_png = bytes;
        }
        if (ok && do_object) {
            auto bytes = std::make_shared<std::string>();
            ok = encode_frame_png(object_img, *bytes, err, opt_.png_level);
            o_png = bytes;
        }
        st.encoded = now_ns();
        if (!ok) {
            std::lock_guard<std::mutex> lk(mu_);
            load_error_ = err;
            continue;
        }
        sheet_png = s_png, object_png = o_png;
        auto f = std::make_shared<Frame>();
        f->number = ++number;
        if (do_sheet) sheet_number = number;
        if (do_object) object_number = number;
        f->sheet_number = sheet_number, f->object_number = object_number;
        f->sheet_png = sheet_png, f->object_png = object_png;
        if (do_object) object_draft = draft;
        f->object_draft = object_draft;
        f->stages = st;
        f->render_ms = double(st.rendered - t0) * 1e-6;
        f->encode_ms = double(st.encoded - st.rendered) * 1e-6;
        {
            std::lock_guard<std::mutex> lk(mu_);
            frame_ = std::move(f);
        }
        frame_cv_.notify_all();
    }
}

bool Session::refresh_graph_material(uint64_t inputs, int64_t& evaluated_ns) {
    // Most frames (a light drag) change nothing in the graph: no copy of the document for those.
    if (graph_->version() == evaluated_graph_ && inputs == evaluated_inputs_) return true;
    uint64_t version = 0;
    const GraphDocument doc = graph_->snapshot(version);
    std::shared_ptr<const render::Material> m;
    std::string error;
    if (!graph_->evaluate(doc, &stop_, m, error)) {
        // The last good material stays on screen; the page shows why the new state has no frame.
        std::lock_guard<std::mutex> lk(mu_);
        if (!stop_) load_error_ = error;
        return false;
    }
    evaluated_graph_ = version, evaluated_inputs_ = inputs;
    evaluated_ns = now_ns();
    std::lock_guard<std::mutex> lk(mu_);
    material_ = std::move(m);
    ++material_version_;
    load_error_.clear();
    return true;
}

void Session::on_folder_events(const fs::path& folder, const std::vector<FolderEvent>& events) {
    if (events.empty()) return;
    const fs::path graph_file = fs::absolute(opt_.graph_file).lexically_normal();
    for (const auto& e : events) {
        if (!e.complete || (folder / e.path).lexically_normal() != graph_file) continue;
        // A half-saved graph file keeps the last good document (file_error says why).
        std::string error;
        graph_->reload_if_changed(error);
        break;
    }
    {
        std::lock_guard<std::mutex> lk(mu_);
        ++inputs_version_;  // path parameters' mtimes are in the cache keys: only readers of changed files run
    }
    request(true, true, now_ns(), 0);
}

// Graph mode: the graph's own folder and the folders of the files it reads, each watched recursively; a
// change re-evaluates once the files being written are closed. An edit that points a path parameter at
// another folder adds that folder's watch (and drops the ones no longer read) before the next wait.
void Session::watch_graph_loop() {
    std::vector<fs::path> folders;
    std::vector<std::unique_ptr<FolderWatcher>> watchers;
    std::vector<pollfd> fds;
    uint64_t watched_version = ~uint64_t(0);
    std::vector<FolderEvent> events;
    std::vector<std::pair<fs::path, std::vector<FolderEvent>>> pending;
    int64_t quiet_since = 0;
    while (!stop_) {
        if (graph_->version() != watched_version) {
            watched_version = graph_->version();
            std::string error;
            watch_exactly(graph_->watched_folders(), folders, watchers, fds, error);
            std::lock_guard<std::mutex> lk(mu_);
            if (!error.empty()) load_error_ = error;
            watching_ = folders;
        }
        for (auto& p : fds) p.revents = 0;
        const int n = ::poll(fds.data(), fds.size(), pending.empty() ? 200 : opt_.retry_ms);
        if (n < 0 && errno != EINTR) return;
        bool any = false;
        for (size_t i = 0; i < watchers.size(); ++i) {
            if (!(fds[i].revents & POLLIN)) continue;
            events.clear();
            if (!watchers[i]->wait(0, events) || events.empty()) continue;
            pending.push_back({folders[i], events});
            any = true;
        }
        if (any) quiet_since = now_ns();
        // Saves come in bursts (temporary file, rename; truncate, write): act once they are quiet.
        if (!pending.empty() && (!any && now_ns() - quiet_since >= int64_t(opt_.retry_ms) * 1000000)) {
            for (const auto& [folder, evs] : pending) on_folder_events(folder, evs);
            pending.clear();
        }
    }
}

void Session::watch_loop() {
    if (graph_) return watch_graph_loop();
    FolderWatcher w;
    std::string error;
    if (!w.open(opt_.material_dir, error)) {
        std::lock_guard<std::mutex> lk(mu_);
        load_error_ = error;
        return;
    }
    {
        std::lock_guard<std::mutex> lk(mu_);
        watching_ = {fs::absolute(opt_.material_dir).lexically_normal()};
    }
    std::vector<FolderEvent> events;
    std::set<fs::path> writing;  // modified or created, not yet closed
    int64_t burst_start = 0;     // first event of changes not yet loaded (0 = none)
    int64_t retry_at = 0;
    int failures = 0;  // in a row: a folder left broken is read once a second, not twenty times
    while (!stop_) {
        const int64_t now = now_ns();
        int timeout = 200;
        if (retry_at) timeout = int(std::max<int64_t>(0, (retry_at - now) / 1000000));
        events.clear();
        if (!w.wait(timeout, events)) {
            std::lock_guard<std::mutex> lk(mu_);
            load_error_ = "the watch of '" + opt_.material_dir.string() + "' failed";
            return;
        }
        for (const auto& e : events) {
            if (!burst_start) burst_start = now_ns();
            if (e.complete) writing.erase(e.path);
            else writing.insert(e.path);
        }
        if (!burst_start) continue;
        const int64_t t = now_ns();
        const bool still_writing = !writing.empty() && t - burst_start < int64_t(opt_.write_wait_ms) * 1000000;
        if (still_writing) {
            if (retry_at <= t) retry_at = t + int64_t(opt_.retry_ms) * 1000000;
            continue;
        }
        if (!events.empty() || t >= retry_at) {
            if (load_from_disk(burst_start, error)) {
                burst_start = 0, retry_at = 0, failures = 0;
                writing.clear();
            } else {
                // Half-written: keep the last good material, say why, and read again shortly.
                std::lock_guard<std::mutex> lk(mu_);
                load_error_ = error;
                const int delay = ++failures > 20 ? 1000 : opt_.retry_ms;
                retry_at = now_ns() + int64_t(delay) * 1000000;
            }
        }
    }
}

bool Session::set_light(double az, double el, std::string& error, bool draft) {
    if (!std::isfinite(az) || az < -360 || az > 360)
        return (error = "light: azimuth must be in [-360, 360] degrees, got " + json(az).dump()), false;
    if (!std::isfinite(el) || el < -90 || el > 90)
        return (error = "light: elevation must be in [-90, 90] degrees, got " + json(el).dump()), false;
    {
        std::lock_guard<std::mutex> lk(mu_);
        azimuth_ = float(az), elevation_ = float(el);
        object_draft_ = draft;
    }
    request(false, true, now_ns(), 0);
    return true;
}

bool Session::set_param(const std::string& node, const std::string& param, const json& value, std::string& error) {
    if (graph_ && node != "preview") {
        std::vector<std::string> invalidated;
        return edit_graph({{"op", "set_param"}, {"node", node}, {"param", param}, {"value", value}}, invalidated,
                          error);
    }
    const NodeDecl* decl = nullptr;
    for (const auto& d : studio_node_decls())
        if (d.type_name == node) decl = &d;
    if (!decl) return (error = "unknown node '" + node + "' (this studio has 'material' and 'preview')"), false;
    const ParamDecl* p = decl->find_param(param);
    if (!p) return (error = "node '" + node + "' has no parameter '" + param + "'"), false;
    const std::string why = check_param_value(*p, value);
    if (!why.empty()) return (error = node + "." + param + ": " + why), false;
    {
        std::lock_guard<std::mutex> lk(mu_);
        params_[node][param] = value;
        ++params_version_;
    }
    // The sheet ignores the object's shape; everything else shows on both.
    request(!(node == "preview" && param == "shape"), true, now_ns(), 0);
    return true;
}

json Session::graph_json() const { return graph_ ? graph_->to_json(false) : json(nullptr); }

uint64_t Session::param_revision(const std::string& node) const {
    if (graph_ && node != "preview") return graph_->revision();
    std::lock_guard<std::mutex> lk(mu_);
    return params_version_;
}

bool Session::edit_graph(const json& op, std::vector<std::string>& invalidated, std::string& error) {
    if (!graph_) return (error = "graph edit: this studio serves a material folder, not a graph"), false;
    const int64_t t = now_ns();
    if (!graph_->apply(op, invalidated, error)) return false;
    if (op.value("op", std::string()) != "set_ui") request(true, true, t, 0);
    return true;
}

bool Session::paint(const PaintStroke& s, std::string& error) {
    if (graph_)
        return (error = "paint: this studio serves a graph, whose specular maps are node results; paint the "
                        "image files the graph reads, or serve the material folder it saves"),
               false;
    std::lock_guard<std::mutex> paint_lock(paint_mu_);
    std::shared_ptr<const render::Material> mat;
    {
        std::lock_guard<std::mutex> lk(mu_);
        mat = material_;
    }
    if (s.map >= int(mat->specular_maps.size()))
        return (error = "paint: the material has " + std::to_string(mat->specular_maps.size()) +
                        " specular map(s); there is no map " + std::to_string(s.map)),
               false;
    json doc;
    const fs::path mj = opt_.material_dir / "material.json";
    if (!core::read_json_file_strict(mj, doc, error)) return false;
    const json specs = doc.value("/maps/specular"_json_pointer, json::array());
    const json entry = specs.is_array() && size_t(s.map) < specs.size() ? specs[size_t(s.map)] : json();
    const auto& map = mat->specular_maps[size_t(s.map)];
    if (map.is_constant() || !entry.is_object() || !entry.contains("file"))
        return (error = "paint: specular_" + std::to_string(s.map) + " is a constant, not an image file"), false;
    OIIO::ImageBuf img;
    img.copy(*map.image, OIIO::TypeDesc::FLOAT);
    paint_stroke(img, s);
    const fs::path file = opt_.material_dir / entry["file"].get<std::string>();
    if (!write_map_atomically(img, file, entry.value("encoding", std::string("srgb")), error)) return false;
    auto next = std::make_shared<render::Material>(*mat);
    next->specular_maps[size_t(s.map)] = render::Map(std::make_shared<const OIIO::ImageBuf>(std::move(img)));
    const int64_t t = now_ns();
    {
        std::lock_guard<std::mutex> lk(mu_);
        material_ = std::move(next);
        ++material_version_;
    }
    request(true, true, t, t);
    return true;
}

bool Session::save(std::string& error) {
    if (graph_) return graph_->save(error);
    json doc;
    const fs::path mj = opt_.material_dir / "material.json";
    if (!core::read_json_file_strict(mj, doc, error)) return false;
    json mp;
    {
        std::lock_guard<std::mutex> lk(mu_);
        mp = params_["material"];
    }
    doc["scalars"]["depth"] = mp["depth"];
    doc["scalars"]["specular_scale"] = mp["specular_scale"];
    doc["scalars"]["tiling"] = {mp["tiling_u"], mp["tiling_v"]};
    if (!core::write_file_atomic(mj, doc.dump(2) + "\n", error)) return false;
    return true;
}

json Session::state_json() const {
    std::lock_guard<std::mutex> lk(mu_);
    json decls = json::array();
    for (const auto& d : studio_node_decls())
        if (!graph_ || d.type_name == "preview") decls.push_back(declaration_to_json(d));
    const int maps = material_ ? int(material_->specular_maps.size()) : 0;
    const glm::ivec2 size = render::sheet_size(opt_.layout, maps);
    json discs = json::array();
    for (int k = 0; k < maps; ++k) {
        const glm::ivec2 o = render::sheet_disc_origin(opt_.layout, k);
        discs.push_back({{"x", o.x}, {"y", o.y}, {"size", opt_.layout.disc_size}});
    }
    json j = {{"source", graph_ ? json{{"kind", "graph"}, {"path", opt_.graph_file.string()}}
                                : json{{"kind", "material"}, {"path", opt_.material_dir.string()}}},
              {"light", {{"azimuth", azimuth_}, {"elevation", elevation_}}},
              {"frame", frame_ ? frame_->number : 0},
              {"params", params_},
              {"params_revision", params_version_},
              {"nodes", decls},
              {"sheet", {{"width", size.x}, {"height", size.y}, {"discs", discs}}},
              {"specular_maps", maps},
              {"graph", graph_ ? graph_->to_json() : json(nullptr)},
              {"watching", json::array()},
              {"error", nullptr}};
    for (const auto& f : watching_) j["watching"].push_back(f.string());
    const std::string error = !load_error_.empty() ? load_error_ : graph_ ? graph_->file_error() : "";
    if (!error.empty()) j["error"] = error;
    if (frame_) {
        j["stages"] = frame_->stages.to_json();
        j["object_draft"] = frame_->object_draft;
        j["render_ms"] = frame_->render_ms;
        j["encode_ms"] = frame_->encode_ms;
    }
    return j;
}

std::shared_ptr<const Frame> Session::newest_frame() const {
    std::lock_guard<std::mutex> lk(mu_);
    return frame_;
}

std::shared_ptr<const Frame> Session::wait_frame(uint64_t after, int timeout_ms) const {
    std::unique_lock<std::mutex> lk(mu_);
    frame_cv_.wait_for(lk, std::chrono::milliseconds(timeout_ms),
                       [&] { return stop_ || (frame_ && frame_->number > after); });
    return frame_;
}

}  // namespace matgraph::studio
