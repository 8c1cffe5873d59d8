// matgraph serve MATERIAL_DIR | GRAPH.json [--port N] [--host H] [--open]: the live studio in the browser.
#include <pthread.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <iostream>
#include <thread>

#include "apps/cli.h"
#include "studio/server/http_server.h"
#include "studio/server/session.h"

extern char** environ;

namespace matgraph::cli {
namespace {

constexpr const char* kUsage =
    "usage: matgraph serve MATERIAL_DIR | GRAPH.json [--port N] [--host 127.0.0.1] [--open]\n\n"
    "Starts the live studio: a local web page showing the specular design sheet and the object preview of\n"
    "the material folder, re-rendered as its map files change on disk (inotify), with a draggable light,\n"
    "sliders for material.json's scalars and a brush for the specular maps. Given a graph file, the page\n"
    "shows the material the graph makes and edits the graph itself: every node's parameters as sliders,\n"
    "connect, disconnect, add and remove nodes, undo/redo, save back to the file; the files the graph reads\n"
    "are watched, and a change re-runs only the nodes that depend on them. Prints one line\n"
    "'studio: http://HOST:PORT/?token=TOKEN'; every request needs that token. --port 0 (the default) takes\n"
    "a free port; --host other than loopback exposes the studio to the network (a warning is printed).\n"
    "--open starts the desktop's browser (xdg-open). Ctrl-C or SIGTERM stops it.\n";

volatile sig_atomic_t g_stop_signal = 0;
void on_stop_signal(int sig) { g_stop_signal = sig; }

bool parse_port(const std::string& text, int& out) {
    try {
        size_t pos = 0;
        out = std::stoi(text, &pos);
        return pos == text.size() && out >= 0 && out <= 65535;
    } catch (...) {
        return false;
    }
}

void open_browser(const std::string& url) {
    pid_t pid = 0;
    const char* argv[] = {"xdg-open", url.c_str(), nullptr};
    if (posix_spawnp(&pid, "xdg-open", nullptr, nullptr, const_cast<char* const*>(argv), environ) != 0)
        std::cerr << "matgraph serve: --open: cannot run xdg-open; open the URL above by hand\n";
}

int serve_cmd(const std::vector<std::string>& args) {
    const char* cmd = "serve";
    std::string source, error;
    studio::ServerOptions so;
    bool open = false;
    for (size_t i = 0; i < args.size(); ++i) {
        std::string v;
        const std::string& a = args[i];
        if (take_value(args, i, "--port", v, error)) {
            if (error.empty() && !parse_port(v, so.port))
                return fail(cmd, "--port: expected an integer in [0, 65535], got '" + v + "'", 2);
        } else if (take_value(args, i, "--host", v, error)) {
            so.host = v;
        } else if (a == "--open") {
            open = true;
        } else if (!a.empty() && a[0] == '-') {
            return fail(cmd, "unknown option '" + a + "' (see matgraph serve --help)", 2);
        } else if (source.empty()) {
            source = a;
        } else {
            return fail(cmd, "unexpected argument '" + a + "'", 2);
        }
        if (!error.empty()) return fail(cmd, error, 2);
    }
    if (source.empty()) return fail(cmd, "needs a material folder or a graph file (see matgraph serve --help)", 2);

    // The signals are taken by the main thread (sigtimedwait), never delivered into a worker mid-write. A
    // thread some library started before this mask (which would leave them unblocked there) gets the handler
    // instead of the default action, which would end the process with files half-written.
    sigset_t sigs;
    sigemptyset(&sigs);
    sigaddset(&sigs, SIGINT);
    sigaddset(&sigs, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &sigs, nullptr);
    struct sigaction sa {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);

    studio::Session session;
    studio::SessionOptions o;
    if (std::filesystem::path(source).extension() == ".json") o.graph_file = source;
    else o.material_dir = source;
    // On loopback bytes are free and time is not: frames go out stored (zlib level 0, half the encode time
    // of level 1); over a network the smaller level-1 frames are worth their encode.
    o.png_level = studio::is_loopback_host(so.host) ? 0 : 1;
    if (!session.start(o, error)) return fail(cmd, error);
    so.web_dir = studio::default_web_dir();
    studio::StudioServer server(session);
    if (!server.bind(so, error)) return fail(cmd, error);
    if (!studio::is_loopback_host(so.host))
        std::cerr << "matgraph serve: warning: --host " << so.host
                  << " is not loopback: anyone who can reach this machine and learns the token can edit the material\n";
    std::error_code ec;
    if (!std::filesystem::exists(so.web_dir / "index.html", ec))
        std::cerr << "matgraph serve: warning: the page is not built (" << so.web_dir.string()
                  << "); the API works. Build it: cd studio/web && npm ci && npm run build\n";
    std::cout << "studio: " << server.url() << std::endl;
    if (open) open_browser(server.url());

    std::atomic<bool> http_done{false};
    std::thread http([&] {
        server.run();
        http_done = true;
    });
    // A signal taken before the server listens would stop nothing (httplib ignores stop() then).
    while (!server.running() && !http_done) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    const timespec tick{0, 20 * 1000 * 1000};
    while (!g_stop_signal) {
        const int s = sigtimedwait(&sigs, nullptr, &tick);
        if (s > 0) g_stop_signal = s;
    }
    const int sig = g_stop_signal;
    // The HTTP handlers (the only writers: brush and save, each temp + rename) finish before run() returns.
    server.stop();
    http.join();
    std::cerr << "matgraph serve: stopped (" << (sig == SIGINT ? "SIGINT" : "SIGTERM") << ")" << std::endl;
    // A frame still rendering writes nothing to disk: leave without waiting for it (within the 1 s promise
    // even when one frame takes longer on a loaded machine).
    std::cout.flush();
    std::_Exit(0);
}

const SubcommandRegistrar reg({"serve", "the live studio: design sheet, object preview, light, brush, in the browser",
                               kUsage, serve_cmd});

}  // namespace
}  // namespace matgraph::cli
