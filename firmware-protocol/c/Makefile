# simucap wire protocol, C99 reference implementation.
#
#   make test        unit tests (built three ways: strict warnings -O2 with the
#                    nibble-table CRC; -fsanitize=address,undefined; and
#                    -DSIMUCAP_CRC_BITWISE), the README's firmware example run
#                    against a simulated host, and the shared vector test
#                    (../vectors/index.tsv), plain and under the sanitizers
#   make size        .text of encoder and decoder for Cortex-M4 (arm-none-eabi-gcc)
#   make diff-rust   optional (needs cargo): C vs Rust decoders on 20000 mutated streams
#   make freestanding  (part of make test) compile the library with -ffreestanding -nostdinc against
#                    gcc's own stddef.h/stdint.h and a stub string.h, proving it
#                    needs nothing else from libc
#   make clean
#
# Build outputs go to build/ (git-ignored).

CC ?= cc
ARM_CC ?= arm-none-eabi-gcc
ARM_SIZE ?= arm-none-eabi-size
ARM_NM ?= arm-none-eabi-nm
PYTHON ?= python3

STD_FLAGS := -std=c99 -Wall -Wextra -Werror -pedantic -Wshadow -Wconversion -Wcast-qual \
             -Wstrict-prototypes -Wmissing-prototypes
SAN_FLAGS := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
ARM_CG := -Os -mcpu=cortex-m4 -mthumb -ffunction-sections -fdata-sections
ARM_FLAGS := $(ARM_CG) $(STD_FLAGS)

B := build
LIB_SRC := simucap_common.c simucap_enc.c simucap_dec.c
LIB_HDR := simucap_wire.h simucap_internal.h
VECTORS ?= ../vectors

.PHONY: all test size freestanding readme-example diff-rust clean

all: test

$(B):
	mkdir -p $(B)

# ---- host tests --------------------------------------------------------------------

$(B)/unit_strict: $(LIB_SRC) $(LIB_HDR) tests/test_unit.c tests/test_util.h | $(B)
	$(CC) $(STD_FLAGS) -O2 -I. -o $@ $(LIB_SRC) tests/test_unit.c -lm

$(B)/unit_asan: $(LIB_SRC) $(LIB_HDR) tests/test_unit.c tests/test_util.h | $(B)
	$(CC) $(STD_FLAGS) -O1 -g $(SAN_FLAGS) -I. -o $@ $(LIB_SRC) tests/test_unit.c -lm

$(B)/unit_bitwise: $(LIB_SRC) $(LIB_HDR) tests/test_unit.c tests/test_util.h | $(B)
	$(CC) $(STD_FLAGS) -O2 -DSIMUCAP_CRC_BITWISE -I. -o $@ $(LIB_SRC) tests/test_unit.c -lm

$(B)/vectors_strict: $(LIB_SRC) $(LIB_HDR) tests/test_vectors.c tests/test_util.h | $(B)
	$(CC) $(STD_FLAGS) -O2 -I. -o $@ $(LIB_SRC) tests/test_vectors.c

$(B)/vectors_asan: $(LIB_SRC) $(LIB_HDR) tests/test_vectors.c tests/test_util.h | $(B)
	$(CC) $(STD_FLAGS) -O1 -g $(SAN_FLAGS) -I. -o $@ $(LIB_SRC) tests/test_vectors.c

EXAMPLE_SRC := examples/firmware_example.c tests/test_example.c
EXAMPLE_DEP := $(EXAMPLE_SRC) examples/firmware_example.h tests/test_util.h

$(B)/example_strict: $(LIB_SRC) $(LIB_HDR) $(EXAMPLE_DEP) | $(B)
	$(CC) $(STD_FLAGS) -O2 -I. -Iexamples -o $@ $(LIB_SRC) $(EXAMPLE_SRC) -lm

$(B)/example_asan: $(LIB_SRC) $(LIB_HDR) $(EXAMPLE_DEP) | $(B)
	$(CC) $(STD_FLAGS) -O1 -g $(SAN_FLAGS) -I. -Iexamples -o $@ $(LIB_SRC) $(EXAMPLE_SRC) -lm

TEST_BINS := $(B)/unit_strict $(B)/unit_asan $(B)/unit_bitwise $(B)/example_strict \
             $(B)/example_asan $(B)/vectors_strict $(B)/vectors_asan

# The README's example (its second ```c block) must compile as it stands.
readme-example: README.md examples/firmware_example.h $(LIB_HDR) | $(B)
	{ echo '#include "firmware_example.h"'; \
	  awk '/^```c$$/ { n++; if (n == 2) { p = 1; next } } p && /^```$$/ { p = 0 } p' README.md; \
	} > $(B)/readme_example.c
	$(CC) -std=c99 -Wall -Wextra -Werror -pedantic -I. -Iexamples -c -o $(B)/readme_example.o \
	  $(B)/readme_example.c
	@echo "readme-example: the README firmware example compiles"

test: $(TEST_BINS) freestanding readme-example
	@echo "== unit tests (-O2, strict warnings)"
	./$(B)/unit_strict
	@echo "== unit tests (-fsanitize=address,undefined)"
	./$(B)/unit_asan
	@echo "== unit tests (-DSIMUCAP_CRC_BITWISE)"
	./$(B)/unit_bitwise
	@echo "== firmware example against a simulated host (-O2, then sanitizers)"
	./$(B)/example_strict
	./$(B)/example_asan
	@echo "== vector test (-O2)"
	./$(B)/vectors_strict $(VECTORS)
	@echo "== vector test (-fsanitize=address,undefined)"
	./$(B)/vectors_asan $(VECTORS)

# ---- Cortex-M4 size ------------------------------------------------------------------
# Object sizes (arm-none-eabi-size, Berkeley format: "text" includes .rodata).
# "encoder" = simucap_enc.o + simucap_common.o, "decoder" = simucap_dec.o +
# simucap_common.o (both need the CRC). The _bitwise objects use the bitwise CRC.

ARM_OBJS := $(B)/arm/simucap_common.o $(B)/arm/simucap_enc.o $(B)/arm/simucap_dec.o \
            $(B)/arm/simucap_common_bitwise.o

$(B)/arm/%.o: %.c $(LIB_HDR)
	@mkdir -p $(B)/arm
	$(ARM_CC) $(ARM_FLAGS) -c -o $@ $<

$(B)/arm/simucap_common_bitwise.o: simucap_common.c $(LIB_HDR)
	@mkdir -p $(B)/arm
	$(ARM_CC) $(ARM_FLAGS) -DSIMUCAP_CRC_BITWISE -c -o $@ $<

# A sample-streaming firmware (examples/firmware_example.c + a do-nothing board
# stub), linked with --gc-sections against newlib-nano: what the library really
# costs once unused functions are dropped.
$(B)/arm/example.elf: $(ARM_OBJS) examples/firmware_example.c examples/firmware_example.h \
                      tests/arm/board_stub.c
	$(ARM_CC) $(ARM_FLAGS) -I. -Iexamples -c -o $(B)/arm/firmware_example.o examples/firmware_example.c
	$(ARM_CC) $(ARM_FLAGS) -I. -Iexamples -c -o $(B)/arm/board_stub.o tests/arm/board_stub.c
	$(ARM_CC) -mcpu=cortex-m4 -mthumb -nostartfiles --specs=nano.specs -Wl,--gc-sections \
	  -Wl,-e,_start -Wl,-Map=$(B)/arm/example.map -o $@ \
	  $(B)/arm/simucap_common.o $(B)/arm/simucap_enc.o $(B)/arm/simucap_dec.o \
	  $(B)/arm/firmware_example.o $(B)/arm/board_stub.o

# Sum the input sections each object contributes to the linked image (from the map).
MAP_SUM := awk 'function hex(s, v, i) { s = tolower(substr(s, 3)); v = 0; \
  for (i = 1; i <= length(s); i++) v = v * 16 + index("0123456789abcdef", substr(s, i, 1)) - 1; \
  return v } /^Linker script and memory map/ { p = 1; next } !p { next } \
  /^ [.]/ { sec = $$1 } \
  NF >= 3 && $$(NF-1) ~ /^0x/ && $$(NF-2) ~ /^0x/ && sec ~ /^[.](text|rodata)/ \
  { f = $$NF; sub(/.*\//, "", f); t[f] += hex($$(NF-1)) } \
  END { for (f in t) if (t[f] > 0) printf "  %-34s %5d bytes\n", f, t[f] }'

size: $(ARM_OBJS) $(B)/arm/example.elf
	@$(ARM_CC) --version | head -n 1
	@echo "code generation flags: $(ARM_CG) (warnings as for the host tests, -Werror)"
	$(ARM_SIZE) $(ARM_OBJS)
	@$(ARM_SIZE) $(B)/arm/simucap_enc.o $(B)/arm/simucap_common.o | \
	  awk 'NR>1 {t+=$$1} END {printf "encoder .text (enc + common, nibble CRC):   %5d bytes\n", t}'
	@$(ARM_SIZE) $(B)/arm/simucap_dec.o $(B)/arm/simucap_common.o | \
	  awk 'NR>1 {t+=$$1} END {printf "decoder .text (dec + common, nibble CRC):   %5d bytes\n", t}'
	@$(ARM_SIZE) $(B)/arm/simucap_enc.o $(B)/arm/simucap_common_bitwise.o | \
	  awk 'NR>1 {t+=$$1} END {printf "encoder .text (enc + common, bitwise CRC):  %5d bytes\n", t}'
	@$(ARM_SIZE) $(B)/arm/simucap_dec.o $(B)/arm/simucap_common_bitwise.o | \
	  awk 'NR>1 {t+=$$1} END {printf "decoder .text (dec + common, bitwise CRC):  %5d bytes\n", t}'
	@echo "undefined symbols of the library objects (must be only mem* and our own):"
	@$(ARM_NM) -u $(B)/arm/simucap_common.o $(B)/arm/simucap_enc.o $(B)/arm/simucap_dec.o | \
	  awk 'NF == 2 {print "  " $$2}' | sort -u
	@echo "linked sample-streaming firmware example (--gc-sections, newlib-nano):"
	$(ARM_SIZE) $(B)/arm/example.elf
	@echo "text + rodata kept per object:"
	@$(MAP_SUM) $(B)/arm/example.map | sort
	@$(ARM_CC) $(ARM_FLAGS) -I. -c -o $(B)/arm/sizes.o tests/arm/sizes.c
	@echo "RAM (bytes, Cortex-M4):"
	@$(ARM_NM) -S $(B)/arm/sizes.o | awk '{ n = $$4; sub(/^sizeof_/, "", n); \
	  v = 0; s = tolower($$2); for (i = 1; i <= length(s); i++) \
	  v = v * 16 + index("0123456789abcdef", substr(s, i, 1)) - 1; printf "  %-24s %5d\n", n, v }'

# ---- libc check ------------------------------------------------------------------------
# -nostdinc removes every system include directory; we add back only gcc's own
# freestanding headers (stddef.h, stdint.h come with the compiler, not libc) and
# tests/freestanding/string.h, which declares just memcpy, memmove, memset.
# A library source including any other header fails to compile here.

GCC_INC := $(shell $(CC) -print-file-name=include)

freestanding: | $(B)
	@for f in $(LIB_SRC); do \
	  echo "$(CC) -std=c99 -ffreestanding -nostdinc -isystem $(GCC_INC) -isystem tests/freestanding -c $$f"; \
	  $(CC) -std=c99 -Wall -Wextra -Werror -pedantic -ffreestanding -nostdinc \
	    -isystem $(GCC_INC) -isystem tests/freestanding -I. -c -o $(B)/fs_$${f%.c}.o $$f || exit 1; \
	done
	@echo "freestanding: OK (only <stddef.h>, <stdint.h>, <string.h> used)"
	@grep -h '^#include' $(LIB_SRC) $(LIB_HDR) | sort | uniq -c

# ---- optional: C vs Rust differential test ------------------------------------------
# Needs cargo. 20000 mutated streams built from the shared vectors: the C and the
# Rust stream decoders must give the same results, re-encodings and sequence
# counters, and both quantisers the same values for 2 million random floats.
# The throwaway Cargo project lives in build/ (path dependency on crates/wire).

DIFF_STREAMS ?= 20000
WIRE_CRATE := $(abspath ../../crates/wire)

diff-rust: $(LIB_SRC) $(LIB_HDR) tests/diff/gen.c tests/diff/main.rs | $(B)
	mkdir -p $(B)/diff/src
	$(CC) -std=c99 -O2 -Wall -Wextra -Werror -I. -o $(B)/diff/gen $(LIB_SRC) tests/diff/gen.c
	printf '[package]\nname = "simucap-c-diff"\nversion = "0.0.0"\nedition = "2021"\npublish = false\n\n[dependencies]\nsimucap-wire = { path = "%s" }\n\n[workspace]\n' '$(WIRE_CRATE)' > $(B)/diff/Cargo.toml
	cp tests/diff/main.rs $(B)/diff/src/main.rs
	cd $(B)/diff && ./gen $(abspath $(VECTORS)) $(DIFF_STREAMS)
	cd $(B)/diff && cargo run -q --release --target-dir target
	cmp $(B)/diff/c_results.txt $(B)/diff/rust_results.txt
	cmp $(B)/diff/c_quant.txt $(B)/diff/rust_quant.txt
	@echo "diff-rust: C and Rust agree on $(DIFF_STREAMS) mutated streams ($$(sed 's/|.*//' $(B)/diff/c_results.txt | wc -w) results) and 2000000 quantisations"

clean:
	rm -rf $(B)
