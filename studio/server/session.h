// matgraph — studio/server/session.h
// The studio's state and its two worker threads: the folder watch (inotify; reloads the material, keeping
// the last good one while a save is half-written) and the render thread (always renders the newest state:
// edits arriving during a frame are merged into the next one, never queued).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "core/watch.h"
#include "graph/node.h"
#include "render/material.h"
#include "render/preview/preview.h"
#include "studio/server/graph_source.h"
#include "studio/server/paint.h"

namespace matgraph::studio {

/// Monotonic clock in nanoseconds (CLOCK_MONOTONIC: the same clock in every process on the machine, so a
/// benchmark can put its own timestamps next to the server's).
int64_t now_ns();

/// When each stage of a frame finished (now_ns; 0 = the stage did not run for this frame). `event` is when
/// the change reached the server (inotify event read, HTTP request parsed).
struct FrameStages {
    int64_t event = 0, decoded = 0, rebuilt = 0, rendered = 0, encoded = 0;
    nlohmann::json to_json() const;
};

/// One rendered frame: both previews as PNG bytes. Immutable once published.
struct Frame {
    uint64_t number = 0;
    uint64_t sheet_number = 0, object_number = 0;  ///< the frames whose sheet / object these are (unchanged
                                                   ///< images are shared, and the page need not fetch them)
    std::shared_ptr<const std::string> sheet_png, object_png;
    bool object_draft = false;  ///< the object at half size, for a light being dragged (see set_light)
    FrameStages stages;
    double render_ms = 0, encode_ms = 0;
};

struct SessionOptions {
    std::filesystem::path material_dir;  ///< serve a material folder, or
    std::filesystem::path graph_file;    ///< a graph (its material output is shown; the page edits the graph)
    render::SheetLayout layout = render::default_sheet_layout();
    int object_size = 512;
    int png_level = 1;        ///< zlib level of the frames
    int retry_ms = 50;        ///< a material that failed to load (mid-save) is read again after this long
    int write_wait_ms = 500;  ///< longest wait for a file still being written (modified, not yet closed)
};

/// The parameters the studio offers for a material folder: node "material" (material.json's scalars, as
/// material_assemble declares them) and node "preview" (object shape, meso mode, light intensity). A served
/// graph has "preview" and its own nodes.
const std::vector<NodeDecl>& studio_node_decls();

class Session {
public:
    Session() = default;
    ~Session();
    Session(const Session&) = delete;
    Session& operator=(const Session&) = delete;

    /// Loads the material (or reads the graph and evaluates its material), renders the first frame and starts
    /// watching. False with the message the CLI prints (naming the folder, file or node) when it cannot.
    bool start(const SessionOptions& o, std::string& error);
    /// Stops both threads (returns within a frame's time).
    void stop();

    /// Each edit validates first and returns false with a message (the state untouched), else schedules a
    /// frame. Light: azimuth in [-360, 360], elevation in [-90, 90] degrees. A `draft` light (one the page
    /// is dragging) renders the object at half size, so frames keep up with the pointer; the light set
    /// without `draft` when the drag ends, or any other edit, renders it whole again.
    bool set_light(double azimuth_deg, double elevation_deg, std::string& error, bool draft = false);
    bool set_param(const std::string& node, const std::string& param, const nlohmann::json& value,
                   std::string& error);
    /// One graph edit (see GraphSource::apply); refused when no graph is served. `invalidated`: the nodes
    /// whose results the edit may change.
    bool edit_graph(const nlohmann::json& op, std::vector<std::string>& invalidated, std::string& error);
    /// Paints into specular map `s.map` and writes the map file (write_map_atomically). Material folders
    /// only: a served graph's maps are node results, not files.
    bool paint(const PaintStroke& s, std::string& error);
    /// Writes the "material" parameters into material.json, or the served graph to its file (temporary
    /// file + rename).
    bool save(std::string& error);
    bool serving_graph() const { return graph_ != nullptr; }
    /// The served graph as state_json's "graph" has it, without the type declarations (null for a folder).
    nlohmann::json graph_json() const;
    /// The revision that holds an accepted set_param() of `node`: the served graph's
    /// (GraphSource::revision()) for its nodes, the studio parameters' (state_json's "params_revision") for
    /// "material" and "preview". Both only grow, so a state at least that new holds the edit.
    uint64_t param_revision(const std::string& node) const;

    /// source, light, frame, params, declarations, sheet layout, last load error.
    nlohmann::json state_json() const;
    std::shared_ptr<const Frame> newest_frame() const;
    /// Waits until a frame newer than `after` exists, stop() is called or `timeout_ms` passes.
    std::shared_ptr<const Frame> wait_frame(uint64_t after, int timeout_ms) const;
    bool stopping() const { return stop_; }

private:
    bool start_graph(std::string& error);
    void start_threads();
    void render_loop();
    void watch_loop();
    void watch_graph_loop();
    bool load_from_disk(int64_t event_ns, std::string& error);
    // Graph mode: re-evaluates the graph when it or the files it reads changed (`evaluated_ns` = when it
    // finished); false when this frame must wait (evaluation failed: the last good material stays, the
    // error is shown).
    bool refresh_graph_material(uint64_t inputs_version, int64_t& evaluated_ns);
    void on_folder_events(const std::filesystem::path& folder, const std::vector<FolderEvent>& events);
    void request(bool sheet, bool object, int64_t event_ns, int64_t decoded_ns);

    SessionOptions opt_;
    mutable std::mutex mu_;
    mutable std::condition_variable work_cv_, frame_cv_;
    std::shared_ptr<const render::Material> material_;  // last good material from disk (or the brush)
    render::MaterialFileCache file_cache_;  // a saved map re-decodes that map only
    uint64_t material_version_ = 0;
    std::unique_ptr<GraphSource> graph_;  // graph mode
    uint64_t inputs_version_ = 0;         // graph mode: bumped when a watched file changes
    uint64_t evaluated_graph_ = 0, evaluated_inputs_ = 0;  // render thread's: what material_ was made from
    nlohmann::json params_;  // {"material": {...}, "preview": {...}}
    uint64_t params_version_ = 0;
    float azimuth_ = -35.f, elevation_ = 35.f;
    bool want_sheet_ = false, want_object_ = false;
    bool object_draft_ = false;  // the newest light is a dragged one
    std::vector<std::filesystem::path> watching_;  // the folders watched now
    FrameStages pending_;
    std::string load_error_;
    std::shared_ptr<const Frame> frame_;
    std::mutex paint_mu_;
    std::atomic<bool> stop_{false};  // also cancels a graph evaluation in progress
    std::thread render_thread_, watch_thread_;
};

}  // namespace matgraph::studio
