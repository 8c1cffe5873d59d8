// bench_studio: the studio's latencies over HTTP on loopback, at the paper's workload (512^2 object + nine
// 170^2 viewports, 256^2 maps, POM + self-shadow).
//   - a specular map saved (written to a temporary file, renamed into place) -> new sheet PNG received;
//   - POST /api/light -> new object PNG received; POST /api/param -> new sheet PNG received;
//   - each split into stages (event, decode, rebuild, render, encode, send; means, which add up to the mean
//     total) from the server's stage times
//     (CLOCK_MONOTONIC, shared with this process), pushed over the event stream;
//   - PNG encode time and size by zlib level for one sheet frame.
// usage: bench_studio [RESULTS_DIR=bench/results] [REPEATS=40]
#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <thread>

#include <httplib.h>
#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include "core/color.h"
#include "graph/memory.h"
#include "render/material.h"
#include "render/shading.h"
#include "studio/server/frame_png.h"
#include "studio/server/http_server.h"
#include "studio/server/session.h"

using namespace matgraph;
using json = nlohmann::json;
namespace fs = std::filesystem;

namespace {

render::Map image_map(int w, int c, const std::function<float(int, int, int)>& f) {
    OIIO::ImageBuf b(OIIO::ImageSpec(w, w, c, OIIO::TypeDesc::FLOAT));
    float* p = static_cast<float*>(b.localpixels());
    for (int y = 0; y < w; ++y)
        for (int x = 0; x < w; ++x)
            for (int k = 0; k < c; ++k) p[(size_t(y) * w + x) * c + k] = f(x, y, k);
    return render::Map(std::make_shared<const OIIO::ImageBuf>(std::move(b)));
}

// A parabolic lobe map: a soft dot of `width` (fraction of the disc) at the centre.
render::Map lobe(int n, float width, float gain, float r, float g, float b) {
    return image_map(n, 3, [=](int x, int y, int c) {
        const float s = (x + 0.5f) / n * 2 - 1, t = (y + 0.5f) / n * 2 - 1;
        const float v = gain * std::exp(-(s * s + t * t) / (2 * width * width));
        return v * (c == 0 ? r : c == 1 ? g : b);
    });
}

render::Material paper_material() {
    render::Material m;
    const int n = 256;
    m.diffuse = image_map(n, 3, [](int x, int y, int c) { return 0.2f + 0.15f * std::sin(x * 0.1f + c) * std::cos(y * 0.07f); });
    m.height = image_map(n, 1, [](int x, int y, int) { return 0.5f + 0.25f * std::sin(x * 0.19f) * std::sin(y * 0.23f); });
    m.index = image_map(n, 2, [](int x, int y, int c) {
        const float a = 0.5f + 0.5f * std::sin(x * 0.05f + y * 0.03f);
        return c == 0 ? a : 1 - a;
    });
    m.specular_mask = image_map(n, 1, [](int x, int, int) { return 0.6f + 0.4f * (x % 32 < 16); });
    m.specular_maps = {lobe(n, 0.25f, 2.f, 1.f, 0.9f, 0.7f), lobe(n, 0.08f, 6.f, 1.f, 1.f, 1.f)};
    m.depth = 0.03f;
    return m;
}

std::string png_bytes(const render::Map& map) {
    std::vector<unsigned char> bytes;
    OIIO::Filesystem::IOVecOutput proxy(bytes);
    const OIIO::ImageBuf& b = *map.image;
    auto out = OIIO::ImageOutput::create("png");
    OIIO::ImageSpec spec(b.spec().width, b.spec().height, 3, OIIO::TypeDesc::UINT16);
    std::vector<float> px(size_t(spec.width) * spec.height * 3);
    b.get_pixels(b.roi(), OIIO::TypeDesc::FLOAT, px.data());
    for (float& v : px) v = matgraph::srgb_encode(std::clamp(v, 0.f, 1.f));
    out->set_ioproxy(&proxy);
    out->open("x.png", spec);
    out->write_image(OIIO::TypeDesc::FLOAT, px.data());
    out->close();
    return std::string(bytes.begin(), bytes.end());
}

// The event stream, read on its own thread: the newest frame event and its stage times.
struct Events {
    std::mutex mu;
    std::condition_variable cv;
    std::map<uint64_t, json> frames;
    uint64_t newest = 0;
    bool done = false;

    void feed(const std::string& msg) {
        const size_t d = msg.find("data: ");
        if (msg.rfind("event: frame", 0) != 0 || d == std::string::npos) return;
        json j = json::parse(msg.substr(d + 6));
        std::lock_guard<std::mutex> lk(mu);
        const uint64_t n = j["frame"].get<uint64_t>();
        newest = std::max(newest, n);
        frames[n] = std::move(j);
        cv.notify_all();
    }
    json wait_after(uint64_t n) {
        std::unique_lock<std::mutex> lk(mu);
        cv.wait_for(lk, std::chrono::seconds(10), [&] { return newest > n; });
        return newest > n ? frames[newest] : json();
    }
    // The first frame after frame n whose cause came at `since` or later (its event stamp): the frame this
    // edit made, not one an earlier edit left on its way.
    json wait_caused_after(uint64_t n, int64_t since) {
        std::unique_lock<std::mutex> lk(mu);
        json found;
        cv.wait_for(lk, std::chrono::seconds(10), [&] {
            for (auto it = frames.upper_bound(n); it != frames.end(); ++it)
                if (it->second["stages"]["event_ns"].get<int64_t>() >= since) return found = it->second, true;
            return false;
        });
        return found;
    }
};

struct Sample {
    double total_ms;
    double event, decode, rebuild, render, encode, send;  // ms per stage
};

double pct(std::vector<double> v, double p) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0 : v[std::min(v.size() - 1, size_t(p * (v.size() - 1) + 0.5))];
}

// Stage split: from `start` (the cause, in this process) to `got` (the PNG received).
Sample split(const json& f, int64_t start, int64_t got) {
    const json& s = f["stages"];
    auto t = [&](const char* k) { return s[k].get<int64_t>(); };
    const int64_t ev = t("event_ns"), dec = t("decoded_ns") ? t("decoded_ns") : ev;
    const int64_t reb = t("rebuilt_ns") ? t("rebuilt_ns") : dec;
    auto ms = [](int64_t a, int64_t b) { return std::max<double>(0, double(b - a) * 1e-6); };
    return {ms(start, got), ms(start, ev), ms(ev, dec), ms(dec, reb), ms(reb, t("rendered_ns")),
            ms(t("rendered_ns"), t("encoded_ns")), ms(t("encoded_ns"), got)};
}

}  // namespace

int main(int argc, char** argv) {
    const fs::path results = argc > 1 ? argv[1] : "bench/results";
    const int repeats = argc > 2 ? std::max(5, std::atoi(argv[2])) : 40;
    // As `matgraph serve` runs (apps/main.cpp): frames' buffers freed and made again are reused, not
    // returned to the kernel and faulted in anew on every frame.
    const bool kept = keep_freed_memory_for_reuse();
    std::printf("allocator keeps freed memory: %s\n", kept ? "yes" : "no");
    fs::create_directories(results);
    const fs::path dir = fs::temp_directory_path() / ("matgraph-bench-studio-" + std::to_string(::getpid()));
    const fs::path mat = dir / "mat", staging = dir / "staging";
    fs::create_directories(staging);
    std::string err;
    render::Material m = paper_material();
    if (!render::save_material(m, mat, err)) return std::cerr << err << "\n", 1;

    studio::Session session;
    studio::SessionOptions so;
    so.material_dir = mat;  // defaults: 512^2 object, the nine 170^2 viewports, POM + shadow
    so.png_level = 0;       // as `matgraph serve` on loopback
    if (!session.start(so, err)) return std::cerr << err << "\n", 1;
    studio::StudioServer server(session);
    studio::ServerOptions o;
    if (!server.bind(o, err)) return std::cerr << err << "\n", 1;
    std::thread http([&] { server.run(); });
    const httplib::Headers auth{{"Authorization", "Bearer " + server.token()}};

    Events events;
    std::thread reader([&] {
        httplib::Client c("127.0.0.1", server.port());
        std::string buf;
        c.Get("/api/events", auth, [&](const char* d, size_t n) {
            buf.append(d, n);
            for (size_t at; (at = buf.find("\n\n")) != std::string::npos;) {
                events.feed(buf.substr(0, at));
                buf.erase(0, at + 2);
            }
            return !events.done;
        });
    });
    httplib::Client c("127.0.0.1", server.port());
    c.set_keep_alive(true);
    c.set_tcp_nodelay(true);  // as browsers do
    events.wait_after(0);

    json doc = json::parse(std::ifstream(mat / "material.json"));
    const fs::path spec_file = mat / doc["maps"]["specular"][1]["file"].get<std::string>();
    const std::string variants[2] = {png_bytes(lobe(256, 0.05f, 8.f, 1.f, 1.f, 1.f)), png_bytes(m.specular_maps[1])};

    std::map<std::string, std::vector<Sample>> runs;
    auto fetch = [&](const char* path) {
        auto r = c.Get(path, auth);
        if (!r || r->status != 200) std::cerr << "GET " << path << " failed\n";
        return studio::now_ns();
    };
    for (int i = 0; i < repeats + 3; ++i) {  // the first three warm up
        // Map saved: written in a folder beside the material (the same file system), renamed into place. A
        // temporary inside the watched folder would make a frame of its own, before the rename.
        const uint64_t before = events.newest;
        const fs::path tmp = staging / "spec.png";
        { std::ofstream(tmp, std::ios::binary) << variants[i % 2]; }
        const int64_t t0 = studio::now_ns();
        fs::rename(tmp, spec_file);
        json f = events.wait_caused_after(before, t0);
        const int64_t t1 = fetch("/api/frame/sheet.png");
        if (i >= 3 && !f.is_null()) runs["file"].push_back(split(f, t0, t1));
        std::this_thread::sleep_for(std::chrono::milliseconds(20));

        // Light moved.
        uint64_t b2 = events.newest;
        int64_t s0 = studio::now_ns();
        c.Post("/api/light", auth, json{{"azimuth", -40 + 10 * (i % 8)}, {"elevation", 30 + (i % 3) * 10}}.dump(),
               "application/json");
        f = events.wait_caused_after(b2, s0);
        int64_t s1 = fetch("/api/frame/object.png");
        if (i >= 3 && !f.is_null()) runs["light"].push_back(split(f, s0, s1));

        // Slider moved.
        b2 = events.newest;
        s0 = studio::now_ns();
        c.Post("/api/param", auth, json{{"node", "material"}, {"param", "specular_scale"}, {"value", 1.0 + (i % 5) * 0.25}}.dump(),
               "application/json");
        f = events.wait_caused_after(b2, s0);
        s1 = fetch("/api/frame/sheet.png");
        if (i >= 3 && !f.is_null()) runs["param"].push_back(split(f, s0, s1));
    }

    std::ofstream csv(results / "studio_latency.csv");
    csv << "edit,samples,median_ms,p95_ms,mean_ms,event_ms,decode_ms,rebuild_ms,render_ms,encode_ms,send_ms\n";
    std::printf("%-6s %4s %9s %8s %8s | mean per stage (ms): %6s %6s %7s %6s %6s %6s\n", "edit", "n", "median", "p95",
                "mean", "event", "decode", "rebuild", "render", "encode", "send");
    for (const char* kind : {"file", "light", "param"}) {
        const auto& v = runs[kind];
        auto col = [&](double Sample::*f) {
            std::vector<double> x;
            for (const auto& s : v) x.push_back(s.*f);
            return x;
        };
        const double med = pct(col(&Sample::total_ms), 0.5), p95 = pct(col(&Sample::total_ms), 0.95);
        // Stages as means: the six stages of a sample add up to its total, so their means add up to the mean
        // total and the chart's stacked bars are the measured time (medians of stages would not add up).
        auto mean = [](const std::vector<double>& x) {
            double sum = 0;
            for (double e : x) sum += e;
            return x.empty() ? 0.0 : sum / double(x.size());
        };
        const double st[6] = {mean(col(&Sample::event)),  mean(col(&Sample::decode)), mean(col(&Sample::rebuild)),
                              mean(col(&Sample::render)), mean(col(&Sample::encode)), mean(col(&Sample::send))};
        const double avg = mean(col(&Sample::total_ms));
        std::printf("%-6s %4zu %7.1fms %6.1fms %6.1fms | %21.1f %6.1f %7.1f %6.1f %6.1f %6.1f\n", kind, v.size(), med, p95,
                    avg, st[0], st[1], st[2], st[3], st[4], st[5]);
        csv << kind << "," << v.size() << "," << med << "," << p95 << "," << avg;
        for (double s : st) csv << "," << s;
        csv << "\n";
    }

    // PNG encode: one sheet frame at each zlib level (the studio uses 0 on loopback, 1 elsewhere).
    {
        auto sm = render::ShadingMaterial::build(m, err);
        OIIO::ImageBuf sheet;
        render::render_design_sheet(*sm, render::default_sheet_layout(), sheet, err);
        std::ofstream z(results / "studio_png_levels.csv");
        z << "zlib_level,encode_ms,bytes\n";
        std::printf("\nPNG encode of one %dx%d sheet frame:\n", sheet.spec().width, sheet.spec().height);
        for (int level : {0, 1, 3, 6, 9}) {
            std::vector<double> t;
            std::string bytes;
            for (int k = 0; k < 15; ++k) {
                const int64_t a = studio::now_ns();
                studio::encode_frame_png(sheet, bytes, err, level);
                t.push_back(double(studio::now_ns() - a) * 1e-6);
            }
            std::printf("  zlib level %d: %6.2f ms, %7zu bytes\n", level, pct(t, 0.5), bytes.size());
            z << level << "," << pct(t, 0.5) << "," << bytes.size() << "\n";
        }
    }
    events.done = true;
    c.Post("/api/light", auth, R"({"azimuth": 0, "elevation": 45})", "application/json");  // wakes the reader
    reader.join();
    server.stop();
    session.stop();
    http.join();
    fs::remove_all(dir);
    std::printf("\nwrote %s/studio_latency.csv and studio_png_levels.csv\n", results.c_str());
    return 0;
}
