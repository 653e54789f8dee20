#include "runtime/core/fileio.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

int file_read_all(const char *path, size_t max_bytes, char **data, size_t *len, diag_sink *d)
{
    *data = NULL;
    *len = 0;
    FILE *fp = fopen(path, "rb");
    if (!fp) return diag_error(d, path, 0, 0, "cannot open: %s", strerror(errno));
    struct stat st;
    if (fstat(fileno(fp), &st) == 0 && S_ISDIR(st.st_mode)) {
        fclose(fp);
        return diag_error(d, path, 0, 0, "is a directory");
    }
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap + 1);
    if (!buf) {
        fclose(fp);
        return diag_error(d, path, 0, 0, "out of memory");
    }
    for (;;) {
        if (n == cap) {
            if (cap >= max_bytes) {
                free(buf);
                fclose(fp);
                return diag_error(d, path, 0, 0, "file is larger than the limit of %zu bytes", max_bytes);
            }
            cap = cap * 2 > max_bytes ? max_bytes : cap * 2;
            char *nb = realloc(buf, cap + 1);
            if (!nb) {
                free(buf);
                fclose(fp);
                return diag_error(d, path, 0, 0, "out of memory");
            }
            buf = nb;
        }
        size_t got = fread(buf + n, 1, cap - n, fp);
        n += got;
        if (got == 0) break;
    }
    int failed = ferror(fp);
    fclose(fp);
    if (failed) {
        free(buf);
        return diag_error(d, path, 0, 0, "read error");
    }
    buf[n] = 0;
    *data = buf;
    *len = n;
    return 0;
}

int atomic_open(atomic_file *af, const char *path, diag_sink *d)
{
    memset(af, 0, sizeof *af);
    if (strcmp(path, "-") == 0) {
        af->fp = stdout;
        return 0;
    }
    size_t n = strlen(path);
    af->path = strdup(path);
    af->tmp_path = malloc(n + 16);
    if (!af->path || !af->tmp_path) {
        atomic_abort(af);
        return diag_error(d, path, 0, 0, "out of memory");
    }
    snprintf(af->tmp_path, n + 16, "%s.tmpXXXXXX", path);
    int fd = mkstemp(af->tmp_path);
    if (fd < 0) {
        int e = errno;
        free(af->tmp_path);
        af->tmp_path = NULL;
        atomic_abort(af);
        return diag_error(d, path, 0, 0, "cannot create: %s", strerror(e));
    }
    fchmod(fd, 0644);
    af->fp = fdopen(fd, "wb");
    if (!af->fp) {
        close(fd);
        atomic_abort(af);
        return diag_error(d, path, 0, 0, "cannot write: %s", strerror(errno));
    }
    return 0;
}

int atomic_commit(atomic_file *af, diag_sink *d)
{
    if (af->fp == stdout) {
        af->fp = NULL;
        return fflush(stdout) == 0 ? 0 : diag_error(d, "-", 0, 0, "write error on standard output");
    }
    int bad = fflush(af->fp) != 0 || ferror(af->fp) || fsync(fileno(af->fp)) != 0;
    bad |= fclose(af->fp) != 0;
    af->fp = NULL;
    if (bad || rename(af->tmp_path, af->path) != 0) {
        int e = errno;
        char *path = strdup(af->path);
        atomic_abort(af);
        diag_error(d, path, 0, 0, "cannot write: %s", strerror(e));
        free(path);
        return -1;
    }
    free(af->tmp_path);
    free(af->path);
    af->tmp_path = af->path = NULL;
    return 0;
}

void atomic_abort(atomic_file *af)
{
    if (af->fp && af->fp != stdout) fclose(af->fp);
    if (af->tmp_path) unlink(af->tmp_path);
    free(af->tmp_path);
    free(af->path);
    memset(af, 0, sizeof *af);
}
