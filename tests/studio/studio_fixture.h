// A studio on a fresh material folder, in-process, for the server tests.
#pragma once

#include <chrono>
#include <thread>

#include <gtest/gtest.h>
#include <httplib.h>
#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include "render/material.h"
#include "studio/server/http_server.h"
#include "studio/server/session.h"
#include "support/test_support.h"

namespace studio_test {

using namespace matgraph;
using json = nlohmann::json;

// 32x32 diffuse, two 32x32 specular maps (a bright blob, and a dimmer one), a height bump.
inline render::Material test_material(float blob = 1.0f) {
    render::Material m;
    auto img = [](OIIO::ImageBuf b) { return render::Map(std::make_shared<const OIIO::ImageBuf>(std::move(b))); };
    m.diffuse = img(test::make_image(32, 32, 3, [](int x, int, int c) { return c == 1 ? 0.3f : 0.1f + x / 64.f; }));
    auto spec = [&](float v) {
        return img(test::make_image(32, 32, 3, [=](int x, int y, int) {
            const float dx = x - 15.5f, dy = y - 15.5f;
            return dx * dx + dy * dy < 30.f ? v : 0.02f;
        }));
    };
    m.specular_maps = {spec(blob), spec(0.4f * blob)};
    m.index = img(test::make_image(32, 32, 2, [](int x, int, int c) { return (x < 16) == (c == 0) ? 1.f : 0.f; }));
    m.height = img(test::make_image(32, 32, 1, [](int x, int y, int) { return 0.5f + 0.3f * std::sin(x * 0.4f + y * 0.2f); }));
    return m;
}

inline std::string png_of(const OIIO::ImageBuf& b) {
    std::vector<unsigned char> bytes;
    OIIO::Filesystem::IOVecOutput proxy(bytes);
    auto out = OIIO::ImageOutput::create("png");
    OIIO::ImageSpec spec(b.spec().width, b.spec().height, b.spec().nchannels, OIIO::TypeDesc::UINT16);
    out->set_ioproxy(&proxy);
    out->open("x.png", spec);
    out->write_image(OIIO::TypeDesc::FLOAT, b.localpixels());
    out->close();
    return std::string(bytes.begin(), bytes.end());
}

// Width and height from a PNG's IHDR.
inline std::pair<int, int> png_size(const std::string& png) {
    auto be = [&](size_t o) {
        return int((unsigned char)png[o]) << 24 | int((unsigned char)png[o + 1]) << 16 |
               int((unsigned char)png[o + 2]) << 8 | int((unsigned char)png[o + 3]);
    };
    if (png.size() < 24 || png.compare(1, 3, "PNG") != 0) return {0, 0};
    return {be(16), be(20)};
}

// Polls `pred` for up to `seconds`.
template <class P>
bool wait_for(P pred, double seconds = 10) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end) {
        if (pred()) return true;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return pred();
}

// Starts `session` with `so`, an HTTP server on it (options `o`) running in `thread`, and waits for the
// first frame; stop_serving undoes it.
inline ::testing::AssertionResult start_serving(studio::Session& session, std::unique_ptr<studio::StudioServer>& server,
                                                std::thread& thread, const studio::SessionOptions& so,
                                                const studio::ServerOptions& o) {
    std::string err;
    if (!session.start(so, err)) return ::testing::AssertionFailure() << "session: " << err;
    server = std::make_unique<studio::StudioServer>(session);
    if (!server->bind(o, err)) return ::testing::AssertionFailure() << "bind: " << err;
    thread = std::thread([&server] { server->run(); });
    if (!wait_for([&] { return session.newest_frame() != nullptr; })) return ::testing::AssertionFailure() << "no first frame";
    return ::testing::AssertionSuccess();
}
inline void stop_serving(studio::Session& session, std::unique_ptr<studio::StudioServer>& server, std::thread& thread) {
    if (server) server->stop();
    session.stop();
    if (thread.joinable()) thread.join();
}

class StudioTest : public ::testing::Test {
protected:
    void SetUp() override {
        std::string err;
        mat_ = dir_ / "mat";
        ASSERT_TRUE(render::save_material(test_material(), mat_, err)) << err;
        web_ = dir_ / "web";
        std::filesystem::create_directories(web_ / "assets");
        test::write_bytes(web_ / "index.html", "<!doctype html><p>studio page</p>");
        test::write_bytes(web_ / "assets" / "app.js", "console.log('app')");
        test::write_bytes(dir_ / "secret.txt", "outside the page");
        studio::SessionOptions so;
        so.material_dir = mat_;
        so.object_size = 96;  // small frames: the tests measure behaviour, not speed
        studio::ServerOptions o;
        o.web_dir = web_;
        ASSERT_TRUE(start_serving(session_, server_, thread_, so, o));
    }
    void TearDown() override { stop_serving(session_, server_, thread_); }

    httplib::Client client() const {
        httplib::Client c("127.0.0.1", server_->port());
        c.set_read_timeout(10);
        return c;
    }
    httplib::Headers auth() const { return {{"Authorization", "Bearer " + server_->token()}}; }
    httplib::Result get(const std::string& path) const { return client().Get(path.c_str(), auth()); }
    httplib::Result post(const std::string& path, const std::string& body) const {
        return client().Post(path.c_str(), auth(), body, "application/json");
    }
    uint64_t frame_number() const {
        auto f = session_.newest_frame();
        return f ? f->number : 0;
    }
    template <class P>
    static bool wait_for(P pred, double seconds = 10) {
        return studio_test::wait_for(pred, seconds);
    }
    std::filesystem::path spec_file(int k) const {
        json doc = json::parse(test::read_text(mat_ / "material.json"));
        return mat_ / doc["maps"]["specular"][k]["file"].get<std::string>();
    }

    test::TempDir dir_{"studio"};
    std::filesystem::path mat_, web_;
    studio::Session session_;
    std::unique_ptr<studio::StudioServer> server_;
    std::thread thread_;
};

}  // namespace studio_test
