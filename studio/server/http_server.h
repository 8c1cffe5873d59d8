// matgraph — studio/server/http_server.h
// The studio's HTTP face (cpp-httplib): the JSON API, the frames, the Server-Sent Events push channel and
// the built page. Every request needs the session token; a foreign Host or Origin is refused.
#pragma once

#include <filesystem>
#include <memory>
#include <set>
#include <string>

#include "studio/server/session.h"

namespace httplib {
class Server;
}

namespace matgraph::studio {

struct ServerOptions {
    std::string host = "127.0.0.1";
    int port = 0;                   ///< 0 = any free port
    std::filesystem::path web_dir;  ///< the built page (studio/web/dist); may be missing (API only)
    std::string token;              ///< "" = a new random one
};

/// True for 127.0.0.0/8, ::1 and "localhost".
bool is_loopback_host(const std::string& host);
/// The built page this binary serves: $MATGRAPH_STUDIO_WEB, the source tree's studio/web/dist (baked in at
/// build time), or share/matgraph/studio beside the binary's folder, the first that has an index.html.
std::filesystem::path default_web_dir();

class StudioServer {
public:
    explicit StudioServer(Session& session);
    ~StudioServer();

    /// Binds the port (so the URL is known before serving). False with a message otherwise.
    bool bind(const ServerOptions& o, std::string& error);
    /// Serves until stop() (blocking).
    void run();
    /// Ends run(): open event streams close within their next wake-up (250 ms).
    void stop();
    /// True once run() is accepting connections (stop() before that would be lost: httplib ignores it).
    bool running() const;

    int port() const { return port_; }
    const std::string& token() const { return token_; }
    /// http://HOST:PORT/?token=TOKEN
    std::string url() const;

private:
    void routes();
    bool host_allowed(const std::string& host_header) const;

    Session& session_;
    std::unique_ptr<httplib::Server> http_;
    ServerOptions opt_;
    std::string token_, cookie_;
    int port_ = 0;
    std::set<std::string> hosts_;  // accepted Host header values
};

}  // namespace matgraph::studio
