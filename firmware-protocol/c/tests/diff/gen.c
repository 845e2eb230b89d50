/*
 * gen.c -- C half of the optional C-vs-Rust differential test (`make diff-rust`).
 *
 * Builds random byte streams by concatenating 1-6 of the shared stream
 * vectors and mutating them (bit flips, byte changes, drops, inserts, runs of
 * non-zero garbage up to 700 bytes), decodes each with the C streaming decoder
 * and writes, per stream, the result tokens (with the re-encoded bytes of
 * every ok frame) and the sequence counters. Also writes 2 million random
 * binary32 inputs and their C quantisation. The Rust half (main.rs) does the
 * same with simucap-wire; the Makefile compares the outputs byte for byte.
 *
 * Usage: gen <vector dir> <streams>   (writes into the current directory)
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "simucap_wire.h"

static uint64_t g_state = 88172645463325252ull; /* xorshift64, fixed seed */

static uint64_t rnd(void)
{
    g_state ^= g_state << 13;
    g_state ^= g_state >> 7;
    g_state ^= g_state << 17;
    return g_state;
}

#define MAX_VEC 512
static uint8_t g_vec[MAX_VEC][4096];
static size_t g_vlen[MAX_VEC];
static uint8_t g_s[65536];

int main(int argc, char **argv)
{
    char path[2048], line[1024];
    FILE *idx, *out, *res, *q, *qr;
    int nv = 0, c, i, ncase;

    if (argc < 3) {
        fprintf(stderr, "usage: gen <vector dir> <streams>\n");
        return 2;
    }
    ncase = atoi(argv[2]);
    snprintf(path, sizeof path, "%s/index.tsv", argv[1]);
    idx = fopen(path, "r");
    if (idx == NULL || fgets(line, sizeof line, idx) == NULL) {
        fprintf(stderr, "cannot read %s\n", path);
        return 1;
    }
    while (fgets(line, sizeof line, idx) != NULL && nv < MAX_VEC) {
        char *tab = strchr(line, '\t');
        FILE *f;
        if (tab == NULL || strncmp(tab + 1, "stream", 6) != 0) {
            continue;
        }
        *tab = '\0';
        snprintf(path, sizeof path, "%s/%s", argv[1], line);
        f = fopen(path, "rb");
        if (f == NULL) {
            return 1;
        }
        g_vlen[nv] = fread(g_vec[nv], 1, sizeof g_vec[nv], f);
        fclose(f);
        nv++;
    }
    fclose(idx);
    if (nv == 0) {
        return 1;
    }
    out = fopen("streams.bin", "wb");
    res = fopen("c_results.txt", "w");
    for (c = 0; c < ncase; c++) {
        size_t len = 0, off = 0;
        int k = 1 + (int)(rnd() % 6), nm = (int)(rnd() % 6);
        uint32_t l32;
        simucap_dec d;
        for (i = 0; i < k; i++) {
            int v = (int)(rnd() % (uint64_t)nv);
            memcpy(g_s + len, g_vec[v], g_vlen[v]);
            len += g_vlen[v];
        }
        for (i = 0; i < nm && len > 1; i++) {
            size_t at = (size_t)(rnd() % len), n, j;
            switch (rnd() % 5) {
            case 0: g_s[at] ^= (uint8_t)(1u << (rnd() % 8)); break;
            case 1: g_s[at] = (uint8_t)rnd(); break;
            case 2: memmove(g_s + at, g_s + at + 1, len - at - 1); len--; break;
            case 3:
                memmove(g_s + at + 1, g_s + at, len - at);
                g_s[at] = (uint8_t)rnd();
                len++;
                break;
            default:
                n = (size_t)(rnd() % 700);
                if (len + n < sizeof g_s) {
                    memmove(g_s + at + n, g_s + at, len - at);
                    for (j = 0; j < n; j++) {
                        g_s[at + j] = (uint8_t)(rnd() | 1u);
                    }
                    len += n;
                }
            }
        }
        l32 = (uint32_t)len;
        fwrite(&l32, 4, 1, out); /* little-endian host assumed (x86-64, aarch64) */
        fwrite(g_s, 1, len, out);
        simucap_dec_init(&d);
        while (off < len) {
            simucap_msg m;
            simucap_result r;
            off += simucap_dec_feed(&d, g_s + off, len - off, &m, &r);
            if (r == SIMUCAP_NEED_MORE) {
                continue;
            }
            fputs(simucap_result_name(r), res);
            if (r == SIMUCAP_OK) {
                uint8_t e[SIMUCAP_MAX_ENCODED_LEN];
                size_t n = simucap_encode(&m, e), j;
                fputc(':', res);
                for (j = 0; j < n; j++) {
                    fprintf(res, "%02x", e[j]);
                }
            }
            fputc(' ', res);
        }
        fprintf(res, "| lost %lu gaps %lu dup %lu reord %lu\n", (unsigned long)d.stats.lost,
                (unsigned long)d.stats.gaps, (unsigned long)d.stats.duplicates,
                (unsigned long)d.stats.reordered);
    }
    fclose(out);
    fclose(res);

    q = fopen("quant.bin", "wb");
    qr = fopen("c_quant.txt", "w");
    for (i = 0; i < 2000000; i++) {
        uint32_t u = (uint32_t)rnd();
        uint8_t e = (uint8_t)(rnd() % 16), fin = 1;
        float x;
        int16_t v;
        if (i % 2) { /* values in and around the representable range */
            int j;
            float f = ((float)(int32_t)u / 2147483648.0f) * 40000.0f;
            for (j = 0; j < e; j++) {
                f *= 0.5f;
            }
            memcpy(&u, &f, 4);
        }
        memcpy(&x, &u, 4);
        v = simucap_quantize(x, e, &fin);
        fwrite(&u, 4, 1, q);
        fwrite(&e, 1, 1, q);
        if (fin) {
            fprintf(qr, "%d\n", v);
        } else {
            fputs("nan\n", qr);
        }
    }
    fclose(q);
    fclose(qr);
    printf("diff-rust: %d streams, 2000000 quantisation inputs written\n", ncase);
    return 0;
}
