#include "tests/support/testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char slots[8][4096];
static int next_slot;

static char *slot(void)
{
    char *s = slots[next_slot];
    next_slot = (next_slot + 1) % 8;
    return s;
}

const char *test_mocap_dir(void)
{
    const char *d = getenv("MOCAP_DIR");
    return d && *d ? d : "../shared/mocap";
}

const char *test_mocap_path(const char *rel)
{
    char *s = slot();
    snprintf(s, sizeof slots[0], "%s/%s", test_mocap_dir(), rel);
    return s;
}

const char *test_tmp_dir(void)
{
    static char dir[256];
    if (!dir[0]) {
        snprintf(dir, sizeof dir, "/tmp/motionc-test-XXXXXX");
        if (!mkdtemp(dir)) fail_msg("mkdtemp failed");
    }
    return dir;
}

const char *test_tmp_path(const char *name)
{
    char *s = slot();
    snprintf(s, sizeof slots[0], "%s/%s", test_tmp_dir(), name);
    return s;
}

void test_write_file(const char *path, const char *text)
{
    FILE *fp = fopen(path, "wb");
    if (!fp) fail_msg("cannot write %s", path);
    fputs(text, fp);
    fclose(fp);
}

char *test_read_bytes(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f) fail_msg("cannot read %s", path);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    if (n < 0) fail_msg("cannot size %s", path);
    char *b = malloc((size_t)n + 1);
    assert_non_null(b);
    assert_int_equal(fread(b, 1, (size_t)n, f), (size_t)n);
    fclose(f);
    b[n] = '\0';
    *len = (size_t)n;
    return b;
}
