// matgraph — studio/server/http_server.cpp
#include "studio/server/http_server.h"

#include <arpa/inet.h>
#include <unistd.h>

#include <cstdlib>
#include <random>
#include <sstream>

#include <httplib.h>

#include "core/read_file.h"

namespace matgraph::studio {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

std::string random_token() {
    std::random_device rd;
    std::string t;
    static const char* hex = "0123456789abcdef";
    for (int i = 0; i < 32; ++i) t += hex[rd() % 16];
    return t;
}

bool same_secret(const std::string& a, const std::string& b) {
    if (a.size() != b.size()) return false;
    unsigned char d = 0;
    for (size_t i = 0; i < a.size(); ++i) d |= static_cast<unsigned char>(a[i] ^ b[i]);
    return d == 0;
}

void send_json(httplib::Response& res, int status, const json& j) {
    res.status = status;
    res.set_header("Cache-Control", "no-store");
    res.set_content(j.dump(), "application/json");
}

void send_error(httplib::Response& res, int status, const std::string& message) {
    send_json(res, status, {{"error", message}});
}

// The body as a JSON object, or a 400 naming what is wrong.
bool body_json(const httplib::Request& req, httplib::Response& res, json& out) {
    out = json::parse(req.body, nullptr, false);
    if (out.is_discarded() || !out.is_object()) {
        send_error(res, 400, "the request body is not a JSON object");
        return false;
    }
    return true;
}

const char* content_type(const fs::path& f) {
    const std::string e = f.extension().string();
    if (e == ".html") return "text/html; charset=utf-8";
    if (e == ".js" || e == ".mjs") return "text/javascript";
    if (e == ".css") return "text/css";
    if (e == ".svg") return "image/svg+xml";
    if (e == ".png") return "image/png";
    if (e == ".json") return "application/json";
    if (e == ".ico") return "image/x-icon";
    return "application/octet-stream";
}

std::string cookie_value(const httplib::Request& req, const std::string& name) {
    const std::string all = req.get_header_value("Cookie");
    std::istringstream in(all);
    std::string part;
    while (std::getline(in, part, ';')) {
        const size_t b = part.find_first_not_of(' ');
        if (b == std::string::npos) continue;
        part = part.substr(b);
        if (part.rfind(name + "=", 0) == 0) return part.substr(name.size() + 1);
    }
    return {};
}

}  // namespace

bool is_loopback_host(const std::string& host) {
    if (host == "localhost" || host == "::1" || host == "[::1]") return true;
    in_addr a{};
    return inet_pton(AF_INET, host.c_str(), &a) == 1 && (ntohl(a.s_addr) >> 24) == 127;
}

fs::path default_web_dir() {
    std::error_code ec;
    if (const char* env = std::getenv("MATGRAPH_STUDIO_WEB")) return env;
    const fs::path baked = MATGRAPH_STUDIO_WEB_DIR;
    if (fs::exists(baked / "index.html", ec)) return baked;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (!ec) {
        const fs::path beside = exe.parent_path().parent_path() / "share" / "matgraph" / "studio";
        if (fs::exists(beside / "index.html", ec)) return beside;
    }
    return baked;
}

StudioServer::StudioServer(Session& session) : session_(session), http_(std::make_unique<httplib::Server>()) {}
StudioServer::~StudioServer() = default;

bool StudioServer::bind(const ServerOptions& o, std::string& error) {
    opt_ = o;
    token_ = o.token.empty() ? random_token() : o.token;
    http_->set_keep_alive_timeout(1);  // idle connections must not hold shutdown up
    // Small requests and frame answers leave at once: with Nagle's algorithm a reply written in two parts
    // waits for the peer's delayed ACK (40 ms on Linux), longer than a whole frame.
    http_->set_tcp_nodelay(true);
    http_->set_read_timeout(5);
    http_->set_payload_max_length(16 << 20);
    http_->new_task_queue = [] { return new httplib::ThreadPool(16); };
    routes();
    port_ = o.port == 0 ? http_->bind_to_any_port(o.host) : (http_->bind_to_port(o.host, o.port) ? o.port : -1);
    if (port_ <= 0)
        return (error = "cannot listen on " + o.host + ":" + std::to_string(o.port) +
                        " (in use, or not an address of this machine)"),
               false;
    cookie_ = "matgraph_studio_" + std::to_string(port_);
    const std::string p = ":" + std::to_string(port_);
    hosts_ = {o.host + p};
    if (is_loopback_host(o.host)) hosts_.insert({"localhost" + p, "127.0.0.1" + p, "[::1]" + p});
    return true;
}

std::string StudioServer::url() const {
    const std::string h = opt_.host.find(':') != std::string::npos ? "[" + opt_.host + "]" : opt_.host;
    return "http://" + h + ":" + std::to_string(port_) + "/?token=" + token_;
}

bool StudioServer::host_allowed(const std::string& host) const {
    if (hosts_.count(host)) return true;
    // Bound to every interface: any name of this machine, on our port (the token still guards).
    if (opt_.host == "0.0.0.0" || opt_.host == "::") {
        const std::string p = ":" + std::to_string(port_);
        return host.size() > p.size() && host.compare(host.size() - p.size(), p.size(), p) == 0;
    }
    return false;
}

void StudioServer::run() { http_->listen_after_bind(); }

void StudioServer::stop() { http_->stop(); }

bool StudioServer::running() const { return http_->is_running(); }

void StudioServer::routes() {
    using HR = httplib::Server::HandlerResponse;
    // Every request: Host and Origin first (DNS rebinding, cross-site pages), then the token.
    http_->set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
        if (!host_allowed(req.get_header_value("Host"))) {
            send_error(res, 403, "forbidden: Host '" + req.get_header_value("Host") + "' is not this server");
            return HR::Handled;
        }
        if (req.has_header("Origin")) {
            const std::string origin = req.get_header_value("Origin");
            if (origin.rfind("http://", 0) != 0 || !host_allowed(origin.substr(7))) {
                send_error(res, 403, "forbidden: Origin '" + origin + "' is not this server");
                return HR::Handled;
            }
        }
        std::string given;
        const std::string auth = req.get_header_value("Authorization");
        if (auth.rfind("Bearer ", 0) == 0) given = auth.substr(7);
        else if (req.has_param("token")) given = req.get_param_value("token");
        else given = cookie_value(req, cookie_);
        if (!same_secret(given, token_)) {
            send_error(res, 401, "unauthorized: this studio needs its token (the URL matgraph serve printed)");
            return HR::Handled;
        }
        // The page's own requests (scripts, the event stream) then carry the token as a same-site cookie.
        if (req.has_param("token"))
            res.set_header("Set-Cookie", cookie_ + "=" + token_ + "; HttpOnly; SameSite=Strict; Path=/");
        return HR::Unhandled;
    });

    http_->Get("/api/state", [this](const httplib::Request&, httplib::Response& res) {
        send_json(res, 200, session_.state_json());
    });
    auto frame_route = [this](bool sheet) {
        return [this, sheet](const httplib::Request&, httplib::Response& res) {
            auto f = session_.newest_frame();
            if (!f) f = session_.wait_frame(0, 5000);
            if (!f) return send_error(res, 503, "no frame rendered yet");
            res.set_header("X-Matgraph-Frame", std::to_string(f->number));
            res.set_header("Cache-Control", "no-store");
            res.set_header("Access-Control-Expose-Headers", "X-Matgraph-Frame");
            const auto& png = sheet ? f->sheet_png : f->object_png;
            res.set_content(*png, "image/png");
        };
    };
    http_->Get("/api/frame/sheet.png", frame_route(true));
    http_->Get("/api/frame/object.png", frame_route(false));

    http_->Post("/api/light", [this](const httplib::Request& req, httplib::Response& res) {
        json j;
        if (!body_json(req, res, j)) return;
        const auto num = [&](const char* k) { return j.contains(k) && j[k].is_number(); };
        if (!num("azimuth") || !num("elevation"))
            return send_error(res, 400, "light: expected {\"azimuth\": degrees, \"elevation\": degrees}");
        if (j.contains("draft") && !j["draft"].is_boolean())
            return send_error(res, 400, "light: \"draft\" must be true or false");
        const uint64_t before = session_.newest_frame() ? session_.newest_frame()->number : 0;
        std::string error;
        if (!session_.set_light(j["azimuth"].get<double>(), j["elevation"].get<double>(), error,
                                j.value("draft", false)))
            return send_error(res, 400, error);
        send_json(res, 200, {{"ok", true}, {"frame", before}});
    });
    http_->Post("/api/param", [this](const httplib::Request& req, httplib::Response& res) {
        json j;
        if (!body_json(req, res, j)) return;
        if (!j.contains("node") || !j["node"].is_string() || !j.contains("param") || !j["param"].is_string() ||
            !j.contains("value"))
            return send_error(res, 400, "param: expected {\"node\": name, \"param\": name, \"value\": value}");
        const uint64_t before = session_.newest_frame() ? session_.newest_frame()->number : 0;
        std::string error;
        if (!session_.set_param(j["node"], j["param"], j["value"], error)) return send_error(res, 400, error);
        // The revision with this edit in it (the graph's, or the studio parameters'): the page shows its
        // value until a state that new arrives.
        send_json(res, 200,
                  {{"ok", true}, {"frame", before}, {"revision", session_.param_revision(j["node"])}});
    });
    // Graph edits (a served graph only): one GraphEditor operation per request; the answer carries the
    // edited document so the page need not ask again.
    http_->Post("/api/graph", [this](const httplib::Request& req, httplib::Response& res) {
        json j;
        if (!body_json(req, res, j)) return;
        std::vector<std::string> invalidated;
        std::string error;
        if (!session_.edit_graph(j, invalidated, error)) return send_error(res, 400, error);
        send_json(res, 200, {{"ok", true}, {"invalidated", invalidated}, {"graph", session_.graph_json()}});
    });
    http_->Post("/api/paint", [this](const httplib::Request& req, httplib::Response& res) {
        json j;
        if (!body_json(req, res, j)) return;
        PaintStroke s;
        std::string error;
        if (!paint_stroke_from_json(j, s, error) || !session_.paint(s, error)) return send_error(res, 400, error);
        send_json(res, 200, {{"ok", true}});
    });
    http_->Post("/api/save", [this](const httplib::Request&, httplib::Response& res) {
        std::string error;
        if (!session_.save(error)) return send_error(res, 500, error);
        send_json(res, 200, {{"ok", true}});
    });

    // The push channel: one "frame" event per new frame (its number and stage times); the page then
    // fetches the images it shows. A slow reader sees only the newest frame.
    http_->Get("/api/events", [this](const httplib::Request&, httplib::Response& res) {
        res.set_header("Cache-Control", "no-store");
        auto last = std::make_shared<uint64_t>(0);
        auto quiet = std::make_shared<int>(0);
        res.set_chunked_content_provider("text/event-stream", [this, last, quiet](size_t, httplib::DataSink& sink) {
            if (session_.stopping() || !http_->is_running()) return false;
            auto f = session_.wait_frame(*last, 250);
            if (session_.stopping()) return false;
            std::string msg;
            if (f && f->number > *last) {
                *last = f->number;
                *quiet = 0;
                const json d = {{"frame", f->number},
                                {"sheet", f->sheet_number},
                                {"object", f->object_number},
                                {"object_draft", f->object_draft},
                                {"stages", f->stages.to_json()},
                                {"render_ms", f->render_ms},
                                {"encode_ms", f->encode_ms},
                                {"sent_ns", now_ns()}};
                msg = "event: frame\ndata: " + d.dump() + "\n\n";
            } else if (++*quiet % 8 == 0) {
                msg = ": idle\n\n";  // finds a closed page within two seconds
            }
            return msg.empty() || sink.write(msg.data(), msg.size());
        });
    });

    // The built page. Paths are checked segment by segment before touching the disk: nothing outside it.
    http_->Get(R"(/(.*))", [this](const httplib::Request& req, httplib::Response& res) {
        std::string rel = req.path.substr(1);
        if (rel.empty()) rel = "index.html";
        fs::path p;
        for (const auto& part : fs::path(rel)) {
            const std::string s = part.string();
            if (s == ".." || s == "." || s == "/" || s.find('\\') != std::string::npos || s.find('\0') != std::string::npos)
                return send_error(res, 404, "not found");
            p /= part;
        }
        const fs::path file = opt_.web_dir / p;
        std::error_code ec;
        if (!fs::is_regular_file(file, ec)) {
            if (rel == "index.html")
                return send_error(res, 404, "the page is not built: run 'npm ci && npm run build' in studio/web");
            return send_error(res, 404, "not found");
        }
        std::string body, error;
        if (!core::read_file_text(file, body, error)) return send_error(res, 500, error);
        res.set_header("Cache-Control", rel == "index.html" ? "no-store" : "max-age=3600");
        res.set_content(body, content_type(file));
    });
}

}  // namespace matgraph::studio
