// check_normal_convention: detect_normal_convention on the shared artist-made texture sets and on Y-flipped
// copies made here, from the normal map alone (curl energy) and with the height map. Every decision is
// compared with the convention in the folder's README.md; abstentions ("unknown") are counted apart.
// Also: whether premultiplied alpha is detected (ground truth: dividing the file by height.png brings the
// decoded length back to 1), and the curl score when premultiplication is not undone.
// The flipped copy mirrors green inside the premultiplied range: g' = alpha - g (alpha = height.png for a
// premultiplied set, 1 otherwise), which is what "flip green" does to such a map before premultiplying.
// Usage: check_normal_convention [textures_dir (default /work/shared/textures)] [out_dir (bench/results)]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "nodes/common.h"
#include "nodes/image/image_edit.h"
#include "nodes/image/image_io.h"
#include "nodes/interchange/normal_convention.h"

using namespace matgraph::nodes;
namespace fs = std::filesystem;

namespace {

// folder -> "opengl"/"directx" from the README table rows that name a convention.
std::map<std::string, std::string> readme_conventions(const fs::path& readme) {
    std::map<std::string, std::string> out;
    std::ifstream in(readme);
    for (std::string line; std::getline(in, line);) {
        if (line.empty() || line[0] != '|') continue;
        const auto first_end = line.find('|', 1);
        if (first_end == std::string::npos) continue;
        std::string name = line.substr(1, first_end - 1);
        name.erase(0, name.find_first_not_of(' '));
        name.erase(name.find_last_not_of(' ') + 1);
        if (line.find("| directx |") != std::string::npos) out[name] = "directx";
        if (line.find("| opengl |") != std::string::npos) out[name] = "opengl";
    }
    return out;
}

double median_length(const std::vector<float>& px, const std::vector<float>* alpha) {
    std::vector<double> len;
    for (size_t i = 0; i * 3 < px.size(); ++i) {
        const double a = alpha ? std::max((*alpha)[i], 1e-3f) : 1.0;
        if (alpha && (*alpha)[i] < 0.05f) continue;
        double s = 0;
        for (int c = 0; c < 3; ++c) s += std::pow(2.0 * px[i * 3 + c] / a - 1.0, 2);
        len.push_back(std::sqrt(s));
    }
    std::nth_element(len.begin(), len.begin() + len.size() / 2, len.end());
    return len[len.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
    const fs::path tex_dir = argc > 1 ? argv[1] : "/work/shared/textures";
    const fs::path out_dir = argc > 2 ? argv[2] : "bench/results";
    const auto truth = readme_conventions(tex_dir / "README.md");
    if (truth.empty()) {
        std::fprintf(stderr, "check_normal_convention: no conventions in %s/README.md\n", tex_dir.string().c_str());
        return 1;
    }
    fs::create_directories(out_dir);
    std::ofstream csv(out_dir / "normal_convention.csv");
    csv << "set,copy,truth,premultiplied_truth,premultiplied_detected,median_alpha,curl_score,curl_score_naive,"
           "corr_y,detected_curl,detected_height,confidence_curl,confidence_height\n";
    std::printf("%-14s %-8s %-8s %3s %3s %7s %7s %7s | %-8s %-8s %5s\n", "set", "copy", "truth", "pmT", "pmD", "curl",
                "naive", "corr_y", "curl", "height", "ok");
    int right = 0, wrong = 0, abstained = 0, pm_right = 0, pm_total = 0;
    for (const auto& [name, conv] : truth) {
        const fs::path dir = tex_dir / name;
        std::string err;
        LoadOptions data;
        data.kind = ImageKind::data;
        OIIO::ImageBuf n_file, h_raw, h;
        if (!load_image(dir / "normal.png", n_file, data, err) || !load_image(dir / "height.png", h_raw, data, err) ||
            !channel_pick(h_raw, "0", h, err)) {
            std::fprintf(stderr, "%s: %s\n", name.c_str(), err.c_str());
            return 1;
        }
        auto px = read_pixels(n_file);
        if (n_file.spec().nchannels != 3) {
            std::fprintf(stderr, "%s: normal.png is not RGB\n", name.c_str());
            return 1;
        }
        const auto hp = read_pixels(h);
        const bool pm_truth = std::abs(median_length(px, &hp) - 1.0) < std::abs(median_length(px, nullptr) - 1.0);
        const int W = n_file.spec().width, H = n_file.spec().height;
        for (int flip = 0; flip < 2; ++flip) {
            std::vector<float> q = px;
            if (flip)
                for (size_t i = 0; i * 3 < q.size(); ++i) q[i * 3 + 1] = (pm_truth ? hp[i] : 1.f) - q[i * 3 + 1];
            const auto img = image_from_pixels(W, H, 3, q);
            const std::string want = flip ? (conv == "opengl" ? "directx" : "opengl") : conv;
            NormalConventionReport alone, with_h, naive;
            DetectConventionOptions opt, no;
            no.premultiplied = "no";
            if (!detect_normal_convention(img, nullptr, opt, alone, err) ||
                !detect_normal_convention(img, &h, opt, with_h, err) ||
                !detect_normal_convention(img, nullptr, no, naive, err)) {
                std::fprintf(stderr, "%s: %s\n", name.c_str(), err.c_str());
                return 1;
            }
            ++pm_total;
            pm_right += alone.premultiplied.premultiplied == pm_truth;
            std::string ok;
            for (const auto* r : {&alone, &with_h}) {
                if (r->convention == "unknown") {
                    ++abstained;
                    ok += "a";
                } else if (r->convention == want) {
                    ++right;
                    ok += "y";
                } else {
                    ++wrong;
                    ok += "N";
                }
            }
            std::printf("%-14s %-8s %-8s %3d %3d %7.3f %7.3f %7.3f | %-8s %-8s %5s\n", name.c_str(),
                        flip ? "flipped" : "file", want.c_str(), int(pm_truth), int(alone.undone), alone.curl.score,
                        naive.curl.score, with_h.height.correlation_y, alone.convention.c_str(),
                        with_h.convention.c_str(), ok.c_str());
            csv << name << ',' << (flip ? "flipped" : "file") << ',' << want << ',' << int(pm_truth) << ','
                << int(alone.undone) << ',' << alone.premultiplied.median_alpha << ',' << alone.curl.score << ','
                << naive.curl.score << ',' << with_h.height.correlation_y << ',' << alone.convention << ','
                << with_h.convention << ',' << alone.confidence << ',' << with_h.confidence << '\n';
        }
    }
    std::printf("decisions: %d right, %d wrong, %d abstained (of %d); premultiplication detected right %d/%d\n", right,
                wrong, abstained, right + wrong + abstained, pm_right, pm_total);
    return wrong == 0 ? 0 : 1;
}
