// `matgraph serve` as a process: the URL line, the warning for a non-loopback host, bad arguments, and
// shutdown on SIGTERM / SIGINT within a second.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <regex>

#include "studio_fixture.h"

using namespace studio_test;

extern char** environ;

namespace {

struct Child {
    pid_t pid = -1;
    int out = -1, err = -1;
};

Child spawn_serve(const std::vector<std::string>& args) {
    Child c;
    int o[2], e[2];
    if (::pipe(o) != 0 || ::pipe(e) != 0) return c;
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, o[1], 1);
    posix_spawn_file_actions_adddup2(&fa, e[1], 2);
    std::vector<std::string> all{MATGRAPH_CLI, "serve"};
    all.insert(all.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : all) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&c.pid, MATGRAPH_CLI, &fa, nullptr, argv.data(), environ) != 0) c.pid = -1;
    posix_spawn_file_actions_destroy(&fa);
    ::close(o[1]), ::close(e[1]);
    c.out = o[0], c.err = e[0];
    return c;
}

// Reads from `fd` until `until` appears or `seconds` pass.
std::string read_until(int fd, const std::string& until, double seconds) {
    std::string got;
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end && got.find(until) == std::string::npos) {
        pollfd p{fd, POLLIN, 0};
        if (::poll(&p, 1, 50) <= 0) continue;
        char buf[512];
        const ssize_t n = ::read(fd, buf, sizeof buf);
        if (n <= 0) break;
        got.append(buf, size_t(n));
    }
    return got;
}

// Waits for the child; returns its exit code (128 + the signal that ended it), or -1 if it is still running
// after `seconds`.
int wait_exit(pid_t pid, double seconds) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end) {
        int status = 0;
        if (::waitpid(pid, &status, WNOHANG) == pid)
            return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return -1;
}

}  // namespace

class ServeCli : public ::testing::TestWithParam<int> {};

TEST_P(ServeCli, PrintsTheUrlServesAndStopsWithinASecond) {
    test::TempDir dir("serve-cli");
    std::string err;
    ASSERT_TRUE(render::save_material(test_material(), dir / "mat", err)) << err;
    Child c = spawn_serve({(dir / "mat").string(), "--port", "0"});
    ASSERT_GT(c.pid, 0);
    const std::string line = read_until(c.out, "\n", 30);
    std::smatch m;
    ASSERT_TRUE(std::regex_search(line, m, std::regex(R"(^studio: http://127\.0\.0\.1:(\d+)/\?token=([0-9a-f]{32})\n)")))
        << line;
    httplib::Client http("127.0.0.1", std::stoi(m[1]));
    auto r = http.Get("/api/state", {{"Authorization", "Bearer " + m[2].str()}});
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200);
    // An open event stream must not hold the shutdown up.
    std::thread sse([&] {
        httplib::Client h("127.0.0.1", std::stoi(m[1]));
        h.Get("/api/events", {{"Authorization", "Bearer " + m[2].str()}}, [](const char*, size_t) { return true; });
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    const auto t0 = std::chrono::steady_clock::now();
    ::kill(c.pid, GetParam());
    const int rc = wait_exit(c.pid, 1.0);
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (rc == -1) ::kill(c.pid, SIGKILL), wait_exit(c.pid, 5);
    sse.join();
    EXPECT_EQ(rc, 0) << "still running after " << took << " s";
    EXPECT_LT(took, 1.0);
    ::close(c.out), ::close(c.err);
}

INSTANTIATE_TEST_SUITE_P(Signals, ServeCli, ::testing::Values(SIGTERM, SIGINT));

TEST(ServeCliArgs, NonLoopbackHostWarnsAndBadArgumentsFail) {
    test::TempDir dir("serve-cli");
    std::string err;
    ASSERT_TRUE(render::save_material(test_material(), dir / "mat", err)) << err;
    Child c = spawn_serve({(dir / "mat").string(), "--host", "0.0.0.0"});
    ASSERT_GT(c.pid, 0);
    const std::string warn = read_until(c.err, "not loopback", 30);
    EXPECT_NE(warn.find("warning: --host 0.0.0.0 is not loopback"), std::string::npos) << warn;
    EXPECT_NE(read_until(c.out, "\n", 10).find("studio: http://0.0.0.0:"), std::string::npos);
    ::kill(c.pid, SIGTERM);
    EXPECT_EQ(wait_exit(c.pid, 5), 0) << "stderr: " << read_until(c.err, "\n\n", 1);
    ::close(c.out), ::close(c.err);

    auto r = test::run_cli("serve");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("needs a material folder"), std::string::npos) << r.err;
    r = test::run_cli("serve '" + (dir / "nowhere").string() + "'");
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("nowhere"), std::string::npos) << r.err;
    r = test::run_cli("serve '" + (dir / "mat").string() + "' --port 70000");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("--port"), std::string::npos) << r.err;
}
