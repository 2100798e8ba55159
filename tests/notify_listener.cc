// systemd's side of sd_notify(3) for the vcan tests: binds a datagram socket at PATH and prints
// each message it gets as "SECONDS MESSAGE" (CLOCK_MONOTONIC; newlines in a message as '|'),
// flushed, until SIGTERM or SIGINT. A PATH starting with '@' is in the abstract namespace (as
// NOTIFY_SOCKET allows), which needs no file system that can hold sockets (user-mode Linux's
// hostfs cannot).   usage: notify_listener PATH
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <csignal>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <string>

namespace {
volatile std::sig_atomic_t stop = 0;
void OnSignal(int) { stop = 1; }
}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: notify_listener PATH\n");
    return 2;
  }
  struct sigaction sa {};
  sa.sa_handler = OnSignal;  // no SA_RESTART: recv returns EINTR
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  const int fd = socket(AF_UNIX, SOCK_DGRAM, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (std::strlen(argv[1]) >= sizeof addr.sun_path) {
    std::fprintf(stderr, "notify_listener: path too long\n");
    return 2;
  }
  const bool abstract = argv[1][0] == '@';
  std::strcpy(addr.sun_path, argv[1]);
  socklen_t length = sizeof addr;
  if (abstract) {
    addr.sun_path[0] = '\0';
    length = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + std::strlen(argv[1]));
  } else {
    unlink(argv[1]);
  }
  if (fd < 0 || bind(fd, reinterpret_cast<const sockaddr*>(&addr), length) != 0) {
    std::perror("notify_listener: bind");
    return 1;
  }
  char buf[4096];
  while (!stop) {
    const ssize_t n = recv(fd, buf, sizeof buf - 1, 0);
    if (n <= 0) continue;
    std::string text(buf, static_cast<size_t>(n));
    for (char& c : text) {
      if (c == '\n') c = '|';
    }
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    std::printf("%.6f %s\n", static_cast<double>(ts.tv_sec) + ts.tv_nsec * 1e-9, text.c_str());
    std::fflush(stdout);
  }
  close(fd);
  if (!abstract) unlink(argv[1]);
  return 0;
}
