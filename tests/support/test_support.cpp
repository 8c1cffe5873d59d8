#include "support/test_support.h"

#include <atomic>
#include <cmath>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

#include <sys/wait.h>

#include <unistd.h>

#include <OpenImageIO/imagebufalgo.h>

namespace matgraph::test {

TempDir::TempDir(const std::string& tag) {
    static std::atomic<int> counter{0};
    path_ = std::filesystem::temp_directory_path() /
            (tag + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
}

TempDir::~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
}

OIIO::ImageBuf make_image(int w, int h, int channels, const std::function<float(int, int, int)>& f) {
    OIIO::ImageBuf img(OIIO::ImageSpec(w, h, channels, OIIO::TypeDesc::FLOAT));
    std::vector<float> px(size_t(w) * h * channels);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < channels; ++c) px[(size_t(y) * w + x) * channels + c] = f(x, y, c);
    img.set_pixels(img.roi(), OIIO::TypeDesc::FLOAT, px.data());
    return img;
}

float max_abs_diff(const OIIO::ImageBuf& a, const OIIO::ImageBuf& b) {
    const auto& sa = a.spec();
    const auto& sb = b.spec();
    if (sa.width != sb.width || sa.height != sb.height || sa.nchannels != sb.nchannels)
        return std::numeric_limits<float>::infinity();
    std::vector<float> pa(sa.image_pixels() * sa.nchannels), pb(pa.size());
    a.get_pixels(a.roi(), OIIO::TypeDesc::FLOAT, pa.data());
    b.get_pixels(b.roi(), OIIO::TypeDesc::FLOAT, pb.data());
    float m = 0.f;
    for (size_t i = 0; i < pa.size(); ++i) m = std::max(m, std::abs(pa[i] - pb[i]));
    return m;
}

void write_bytes(const std::filesystem::path& file, const std::string& bytes) {
    std::ofstream out(file, std::ios::binary);
    out << bytes;
}

std::string read_text(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

CliResult run_cli(const std::string& args, const std::string& env) {
    static std::atomic<int> counter{0};
    const int n = counter++;
    const auto tmp = std::filesystem::temp_directory_path();
    const auto tag = std::to_string(::getpid()) + "-" + std::to_string(n);
    const auto out = tmp / ("mg-cli-out-" + tag), err = tmp / ("mg-cli-err-" + tag);
    const std::string cmd = env + " '" + std::string(MATGRAPH_CLI) + "' " + args + " >'" + out.string() + "' 2>'" +
                            err.string() + "'";
    const int status = std::system(cmd.c_str());
    CliResult r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = read_text(out);
    r.err = read_text(err);
    std::error_code ec;
    std::filesystem::remove(out, ec);
    std::filesystem::remove(err, ec);
    return r;
}

}  // namespace matgraph::test
