/* testutil.h — helpers shared by the cmocka tests. */
#ifndef MC_TESTUTIL_H
#define MC_TESTUTIL_H

#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

/* Directory of the real capture (env MOCAP_DIR, default ../shared/mocap). */
const char *test_mocap_dir(void);
/* MOCAP_DIR joined with a relative path, in a static buffer per call slot (8 slots). */
const char *test_mocap_path(const char *rel);
/* A fresh temporary directory for this test process (removed by nobody: lives in /tmp). */
const char *test_tmp_dir(void);
/* Path in the temporary directory, static buffer slots like test_mocap_path. */
const char *test_tmp_path(const char *name);
/* Writes text to a file; fails the test on error. */
void test_write_file(const char *path, const char *text);
/* A whole file's bytes (NUL-terminated, malloc'd; *len excludes the NUL); fails the test if it cannot be read. */
char *test_read_bytes(const char *path, size_t *len);

#endif
