// The libc entry points of libpoolcap-v4l2replay.so. Each one asks whether its path or
// descriptor is the replay device's; if not, it calls the real function unchanged.
//
// Without POOLCAP_REPLAY_FILE in the environment the library does nothing at all.
#include <dirent.h>
#include <dlfcn.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <atomic>
#include <map>
#include <mutex>
#include <cerrno>
#include <cstring>
#include <string>

#include "device.h"
#include "real.h"
#include "sysfs.h"

using poolcap::replay::Device;
using poolcap::replay::is_ours;

namespace poolcap::replay {

namespace {
std::atomic<uint8_t> g_ours[kMaxFd];

template <class F>
F next(const char* name) {
  return reinterpret_cast<F>(dlsym(RTLD_NEXT, name));
}

#define REAL(name, type) static const auto real_##name = next<type>(#name)

bool active() {
  static const bool on = getenv("POOLCAP_REPLAY_FILE") != nullptr;
  return on;
}

const std::string& device_path() {
  static const std::string p = getenv("POOLCAP_REPLAY_DEVICE") ? getenv("POOLCAP_REPLAY_DEVICE") : "/dev/video0";
  return p;
}

bool is_device_path(const char* path) { return active() && path && device_path() == path; }

// Not inlined: glibc declares these paths nonnull, but real callers do pass NULL.
__attribute__((noinline)) bool is_empty(const char* path) { return path && !*path; }

}  // namespace

bool is_ours(int fd) { return fd >= 0 && fd < kMaxFd && g_ours[fd].load(std::memory_order_acquire); }
void mark_ours(int fd, bool ours) {
  if (fd >= 0 && fd < kMaxFd) g_ours[fd].store(ours ? 1 : 0, std::memory_order_release);
}

namespace real {
int open(const char* path, int flags, mode_t mode) {
  REAL(open, int (*)(const char*, int, ...));
  return real_open(path, flags, mode);
}
int close(int fd) {
  REAL(close, int (*)(int));
  return real_close(fd);
}
int fcntl(int fd, int cmd, long arg) {
  REAL(fcntl, int (*)(int, int, ...));
  return real_fcntl(fd, cmd, arg);
}
void* mmap(void* addr, size_t length, int prot, int flags, int fd, off_t offset) {
  REAL(mmap, void* (*)(void*, size_t, int, int, int, off_t));
  return real_mmap(addr, length, prot, flags, fd, offset);
}
int munmap(void* addr, size_t length) {
  REAL(munmap, int (*)(void*, size_t));
  return real_munmap(addr, length);
}
}  // namespace real

namespace {

int open_device(int flags) {
  Device* dev = Device::instance();
  if (!dev) {
    errno = ENODEV;  // misconfigured: the reason was printed once
    return -1;
  }
  return dev->open(flags);
}

// A sysfs file of the device, opened from memory: its descriptor, or kNotOurs.
int open_sysfs(const char* path) { return active() ? sysfs_open(path) : kNotOurs; }
bool stat_sysfs(const char* path, struct stat* st) { return active() && sysfs_stat(path, st); }

int stat_device(struct stat* st) {
  Device* dev = Device::instance();
  if (!dev || !dev->present()) {
    errno = ENOENT;
    return -1;
  }
  dev->fill_stat(st);
  return 0;
}

// Listings of /dev that still owe the client our node's entry (device discovery, e.g.
// v4l2-ctl --list-devices, reads /dev with readdir).
std::mutex g_dirs_mu;
std::map<DIR*, bool> g_dev_dirs;

bool is_dev_dir(const char* name) { return name && (!std::strcmp(name, "/dev") || !std::strcmp(name, "/dev/")); }

std::string node_name() { return device_path().substr(device_path().rfind('/') + 1); }

// After the real entries, our node's (once), for a tracked listing of /dev.
template <class Ent>
Ent* with_our_entry(DIR* d, Ent* e) {
  if (e) return e;
  std::lock_guard<std::mutex> g(g_dirs_mu);
  auto it = g_dev_dirs.find(d);
  if (it == g_dev_dirs.end() || !it->second) return nullptr;
  it->second = false;
  static thread_local Ent ent;
  std::memset(&ent, 0, sizeof ent);
  const std::string n = node_name();
  std::strncpy(ent.d_name, n.c_str(), sizeof ent.d_name - 1);
  ent.d_type = DT_CHR;
  ent.d_ino = 1;
  ent.d_reclen = sizeof ent;
  return &ent;
}

}  // namespace
}  // namespace poolcap::replay

using namespace poolcap::replay;

#pragma GCC visibility push(default)
extern "C" {

// ------------------------------------------------------------------------- open family

#define OPEN_BODY(realname, ...)                                   \
  mode_t mode = 0;                                                 \
  if (flags & (O_CREAT | O_TMPFILE)) {                             \
    va_list ap;                                                    \
    va_start(ap, flags);                                           \
    mode = va_arg(ap, mode_t);                                     \
    va_end(ap);                                                    \
  }                                                                \
  if (is_device_path(path)) return open_device(flags);             \
  if (int s = open_sysfs(path); s != kNotOurs) return s;           \
  REAL(realname, int (*)(__VA_ARGS__, ...));

int open(const char* path, int flags, ...) {
  OPEN_BODY(open, const char*, int);
  return real_open(path, flags, mode);
}

int open64(const char* path, int flags, ...) {
  OPEN_BODY(open64, const char*, int);
  return real_open64(path, flags, mode);
}

int __open_2(const char* path, int flags) {
  if (is_device_path(path)) return open_device(flags);
  if (int s = open_sysfs(path); s != kNotOurs) return s;
  REAL(__open_2, int (*)(const char*, int));
  return real___open_2(path, flags);
}

int __open64_2(const char* path, int flags) {
  if (is_device_path(path)) return open_device(flags);
  if (int s = open_sysfs(path); s != kNotOurs) return s;
  REAL(__open64_2, int (*)(const char*, int));
  return real___open64_2(path, flags);
}

int openat(int dirfd, const char* path, int flags, ...) {
  OPEN_BODY(openat, int, const char*, int);
  return real_openat(dirfd, path, flags, mode);
}

int openat64(int dirfd, const char* path, int flags, ...) {
  OPEN_BODY(openat64, int, const char*, int);
  return real_openat64(dirfd, path, flags, mode);
}

int __openat_2(int dirfd, const char* path, int flags) {
  if (is_device_path(path)) return open_device(flags);
  if (int s = open_sysfs(path); s != kNotOurs) return s;
  REAL(__openat_2, int (*)(int, const char*, int));
  return real___openat_2(dirfd, path, flags);
}

int __openat64_2(int dirfd, const char* path, int flags) {
  if (is_device_path(path)) return open_device(flags);
  if (int s = open_sysfs(path); s != kNotOurs) return s;
  REAL(__openat64_2, int (*)(int, const char*, int));
  return real___openat64_2(dirfd, path, flags);
}

FILE* fopen(const char* path, const char* mode) {
  if (int s = open_sysfs(path); s != kNotOurs) return s < 0 ? nullptr : fdopen(s, "r");
  REAL(fopen, FILE* (*)(const char*, const char*));
  return real_fopen(path, mode);
}

FILE* fopen64(const char* path, const char* mode) {
  if (int s = open_sysfs(path); s != kNotOurs) return s < 0 ? nullptr : fdopen(s, "r");
  REAL(fopen64, FILE* (*)(const char*, const char*));
  return real_fopen64(path, mode);
}

DIR* opendir(const char* name) {
  REAL(opendir, DIR* (*)(const char*));
  DIR* d = real_opendir(name);
  if (d && active() && is_dev_dir(name)) {
    struct stat st;
    REAL(stat, int (*)(const char*, struct stat*));
    const bool real_node = real_stat(device_path().c_str(), &st) == 0;  // then it is listed anyway
    Device* dev = real_node ? nullptr : Device::instance();
    if (dev && !dev->vanished()) {
      std::lock_guard<std::mutex> g(g_dirs_mu);
      g_dev_dirs[d] = true;
    }
  }
  return d;
}

struct dirent* readdir(DIR* d) {
  REAL(readdir, struct dirent* (*)(DIR*));
  return with_our_entry(d, real_readdir(d));
}

struct dirent64* readdir64(DIR* d) {
  REAL(readdir64, struct dirent64* (*)(DIR*));
  return with_our_entry(d, real_readdir64(d));
}

int closedir(DIR* d) {
  {
    std::lock_guard<std::mutex> g(g_dirs_mu);
    g_dev_dirs.erase(d);
  }
  REAL(closedir, int (*)(DIR*));
  return real_closedir(d);
}

int access(const char* path, int mode) {
  if (is_device_path(path)) {
    struct stat st;
    return stat_device(&st);
  }
  struct stat st;
  if (stat_sysfs(path, &st)) return (mode & W_OK) ? (errno = EACCES, -1) : 0;
  REAL(access, int (*)(const char*, int));
  return real_access(path, mode);
}

int faccessat(int dirfd, const char* path, int mode, int flags) {
  if (is_device_path(path)) {
    struct stat st;
    return stat_device(&st);
  }
  struct stat st;
  if (stat_sysfs(path, &st)) return (mode & W_OK) ? (errno = EACCES, -1) : 0;
  REAL(faccessat, int (*)(int, const char*, int, int));
  return real_faccessat(dirfd, path, mode, flags);
}

// ------------------------------------------------------------------------- descriptors

int close(int fd) {
  if (is_ours(fd)) return Device::instance()->close(fd);
  return real::close(fd);
}

int dup(int fd) {
  REAL(dup, int (*)(int));
  int n = real_dup(fd);
  if (n >= 0 && is_ours(fd)) Device::instance()->dup_registered(fd, n);
  return n;
}

int dup2(int fd, int fd2) {
  REAL(dup2, int (*)(int, int));
  if (fd != fd2 && is_ours(fd2)) Device::instance()->forget(fd2);
  int n = real_dup2(fd, fd2);
  if (n >= 0 && fd != fd2 && is_ours(fd)) Device::instance()->dup_registered(fd, n);
  return n;
}

int dup3(int fd, int fd2, int flags) {
  REAL(dup3, int (*)(int, int, int));
  if (fd != fd2 && is_ours(fd2)) Device::instance()->forget(fd2);
  int n = real_dup3(fd, fd2, flags);
  if (n >= 0 && is_ours(fd)) Device::instance()->dup_registered(fd, n);
  return n;
}

static int fcntl_common(int fd, int cmd, long arg) {
  int r = real::fcntl(fd, cmd, arg);
  if (r >= 0 && (cmd == F_DUPFD || cmd == F_DUPFD_CLOEXEC) && is_ours(fd)) Device::instance()->dup_registered(fd, r);
  return r;
}

int fcntl(int fd, int cmd, ...) {
  va_list ap;
  va_start(ap, cmd);
  long arg = va_arg(ap, long);  // every fcntl argument is an int or a pointer
  va_end(ap);
  return fcntl_common(fd, cmd, arg);
}

int fcntl64(int fd, int cmd, ...) {
  va_list ap;
  va_start(ap, cmd);
  long arg = va_arg(ap, long);
  va_end(ap);
  return fcntl_common(fd, cmd, arg);
}

ssize_t read(int fd, void* buf, size_t n) {
  if (is_ours(fd)) {  // no V4L2_CAP_READWRITE: read() is not a way to capture here
    errno = EINVAL;
    return -1;
  }
  REAL(read, ssize_t (*)(int, void*, size_t));
  return real_read(fd, buf, n);
}

ssize_t write(int fd, const void* buf, size_t n) {
  if (is_ours(fd)) {
    errno = EINVAL;
    return -1;
  }
  REAL(write, ssize_t (*)(int, const void*, size_t));
  return real_write(fd, buf, n);
}

int ioctl(int fd, unsigned long request, ...) {
  va_list ap;
  va_start(ap, request);
  void* arg = va_arg(ap, void*);
  va_end(ap);
  if (is_ours(fd)) return Device::instance()->ioctl(fd, request, arg);
  REAL(ioctl, int (*)(int, unsigned long, ...));
  return real_ioctl(fd, request, arg);
}

void* mmap(void* addr, size_t length, int prot, int flags, int fd, off_t offset) {
  if (is_ours(fd)) return Device::instance()->mmap(addr, length, prot, flags, fd, offset);
  return real::mmap(addr, length, prot, flags, fd, offset);
}

void* mmap64(void* addr, size_t length, int prot, int flags, int fd, off_t offset) {
  return mmap(addr, length, prot, flags, fd, offset);
}

int munmap(void* addr, size_t length) {
  if (Device* dev = Device::existing()) dev->munmap_notify(addr, length);  // never creates it
  return real::munmap(addr, length);
}

// ------------------------------------------------------------------------- stat family

#define STAT_PATH(realname, st_type)                          \
  int realname(const char* path, struct st_type* st) {        \
    if (is_device_path(path)) return stat_device(reinterpret_cast<struct stat*>(st)); \
    REAL(realname, int (*)(const char*, struct st_type*));    \
    if (stat_sysfs(path, reinterpret_cast<struct stat*>(st))) return 0; \
    return real_##realname(path, st);                         \
  }

STAT_PATH(stat, stat)
STAT_PATH(lstat, stat)
STAT_PATH(stat64, stat64)
STAT_PATH(lstat64, stat64)

int fstat(int fd, struct stat* st) {
  if (is_ours(fd)) return stat_device(st);
  REAL(fstat, int (*)(int, struct stat*));
  return real_fstat(fd, st);
}

int fstat64(int fd, struct stat64* st) {
  if (is_ours(fd)) return stat_device(reinterpret_cast<struct stat*>(st));
  REAL(fstat64, int (*)(int, struct stat64*));
  return real_fstat64(fd, st);
}

int fstatat(int dirfd, const char* path, struct stat* st, int flags) {
  if (is_device_path(path) || ((flags & AT_EMPTY_PATH) && is_empty(path) && is_ours(dirfd))) return stat_device(st);
  REAL(fstatat, int (*)(int, const char*, struct stat*, int));
  if (stat_sysfs(path, reinterpret_cast<struct stat*>(st))) return 0;
  return real_fstatat(dirfd, path, st, flags);
}

int fstatat64(int dirfd, const char* path, struct stat64* st, int flags) {
  if (is_device_path(path) || ((flags & AT_EMPTY_PATH) && is_empty(path) && is_ours(dirfd)))
    return stat_device(reinterpret_cast<struct stat*>(st));
  REAL(fstatat64, int (*)(int, const char*, struct stat64*, int));
  if (stat_sysfs(path, reinterpret_cast<struct stat*>(st))) return 0;
  return real_fstatat64(dirfd, path, st, flags);
}

// glibc < 2.33 binaries call these versioned wrappers instead.
int __xstat(int ver, const char* path, struct stat* st) {
  if (is_device_path(path)) return stat_device(st);
  REAL(__xstat, int (*)(int, const char*, struct stat*));
  if (stat_sysfs(path, reinterpret_cast<struct stat*>(st))) return 0;
  return real___xstat(ver, path, st);
}
int __xstat64(int ver, const char* path, struct stat64* st) {
  if (is_device_path(path)) return stat_device(reinterpret_cast<struct stat*>(st));
  REAL(__xstat64, int (*)(int, const char*, struct stat64*));
  if (stat_sysfs(path, reinterpret_cast<struct stat*>(st))) return 0;
  return real___xstat64(ver, path, st);
}
int __lxstat(int ver, const char* path, struct stat* st) {
  if (is_device_path(path)) return stat_device(st);
  REAL(__lxstat, int (*)(int, const char*, struct stat*));
  if (stat_sysfs(path, reinterpret_cast<struct stat*>(st))) return 0;
  return real___lxstat(ver, path, st);
}
int __lxstat64(int ver, const char* path, struct stat64* st) {
  if (is_device_path(path)) return stat_device(reinterpret_cast<struct stat*>(st));
  REAL(__lxstat64, int (*)(int, const char*, struct stat64*));
  if (stat_sysfs(path, reinterpret_cast<struct stat*>(st))) return 0;
  return real___lxstat64(ver, path, st);
}
int __fxstat(int ver, int fd, struct stat* st) {
  if (is_ours(fd)) return stat_device(st);
  REAL(__fxstat, int (*)(int, int, struct stat*));
  return real___fxstat(ver, fd, st);
}
int __fxstat64(int ver, int fd, struct stat64* st) {
  if (is_ours(fd)) return stat_device(reinterpret_cast<struct stat*>(st));
  REAL(__fxstat64, int (*)(int, int, struct stat64*));
  return real___fxstat64(ver, fd, st);
}
int __fxstatat(int ver, int dirfd, const char* path, struct stat* st, int flags) {
  if (is_device_path(path)) return stat_device(st);
  REAL(__fxstatat, int (*)(int, int, const char*, struct stat*, int));
  if (stat_sysfs(path, reinterpret_cast<struct stat*>(st))) return 0;
  return real___fxstatat(ver, dirfd, path, st, flags);
}
int __fxstatat64(int ver, int dirfd, const char* path, struct stat64* st, int flags) {
  if (is_device_path(path)) return stat_device(reinterpret_cast<struct stat*>(st));
  REAL(__fxstatat64, int (*)(int, int, const char*, struct stat64*, int));
  if (stat_sysfs(path, reinterpret_cast<struct stat*>(st))) return 0;
  return real___fxstatat64(ver, dirfd, path, st, flags);
}

int statx(int dirfd, const char* path, int flags, unsigned int mask, struct statx* stx) {
  if (is_device_path(path) || ((flags & AT_EMPTY_PATH) && is_empty(path) && is_ours(dirfd))) {
    struct stat st;
    if (stat_device(&st) != 0) return -1;
    std::memset(stx, 0, sizeof *stx);
    stx->stx_mask = STATX_BASIC_STATS;
    stx->stx_mode = uint16_t(st.st_mode);
    stx->stx_nlink = uint32_t(st.st_nlink);
    stx->stx_uid = st.st_uid;
    stx->stx_gid = st.st_gid;
    stx->stx_ino = st.st_ino;
    stx->stx_blksize = uint32_t(st.st_blksize);
    stx->stx_rdev_major = major(st.st_rdev);
    stx->stx_rdev_minor = minor(st.st_rdev);
    stx->stx_dev_major = major(st.st_dev);
    stx->stx_dev_minor = minor(st.st_dev);
    return 0;
  }
  REAL(statx, int (*)(int, const char*, int, unsigned int, struct statx*));
  return real_statx(dirfd, path, flags, mask, stx);
}

}  // extern "C"
#pragma GCC visibility pop
