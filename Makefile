# motionc — one non-recursive Makefile. Every output goes under $(B).
#
#   make            optimised build of build/rel/motionc
#   make demo       deps + build + default model + example
#   make check      deps + ASan/UBSan build + unit and end-to-end tests
#   make bench      deps + optimised build + benchmarks (figures only)
#   make fuzz       libFuzzer harnesses (clang)
#
# B selects the build directory (variant); SAN=1 builds with sanitizers.
# Parallel work in one checkout can use separate variants: make check B=build/mine

B     ?= build/rel
SAN   ?= 0
MOCAP ?= ../shared/mocap

CC  ?= cc
CXX ?= g++
ifeq ($(CC),cc)
CC := gcc
endif

OPT_FLAGS := -O2 -g
ifeq ($(SAN),1)
OPT_FLAGS := -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=undefined
endif

WARN      := -Wall -Wextra -Werror
CPPFLAGS  := -I. -I$(B)/gen -D_POSIX_C_SOURCE=200809L -MMD -MP
CFLAGS    := -std=c11 $(OPT_FLAGS) $(WARN)
CXXFLAGS  := -std=c++17 $(OPT_FLAGS) $(WARN) -I/usr/include/eigen3
GEN_CFLAGS := -std=c11 $(OPT_FLAGS) -w
LDFLAGS   := $(OPT_FLAGS)
LDLIBS    := -lceres -lglog -lgsl -llapacke -lopenblas -ljansson -lsqlite3 -lcairo -lcmocka -lstdc++ -lpthread -lm

DEB_PACKAGES := make gcc g++ pkg-config re2c lemon sqlite3 libsqlite3-dev libceres-dev libgoogle-glog-dev \
	libgsl-dev liblapacke-dev libopenblas-dev libjansson-dev libcmocka-dev libcairo2-dev clang libclang-rt-14-dev

.PHONY: all deps demo check bench fuzz clean tests run-tests model
.DEFAULT_GOAL := all
.SECONDARY:

# ---------------------------------------------------------------- sources
CORE_SRC     := $(wildcard runtime/core/*.c)
SYNTH_SRC    := $(wildcard runtime/synth/*.c)
SYNTH_CXX    := $(wildcard runtime/synth/*.cc)
OFFLINE_SRC  := $(wildcard runtime/offline/*.c)
KB_SRC       := $(wildcard kb/*.c)
GRAMMAR_SRC  := $(wildcard grammar/*.c)
COMPILER_SRC := $(wildcard compiler/*.c)
CLI_SRC      := $(filter-out compiler/cli/main.c,$(wildcard compiler/cli/*.c))

obj = $(patsubst %.c,$(B)/obj/%.o,$(patsubst %.cc,$(B)/obj/%.o,$(1)))

# Generated front end: re2c lexer and lemon parser (relaxed warnings).
GEN_LEXER  := $(if $(wildcard grammar/lexer.re),$(B)/gen/lexer.c)
GEN_PARSER := $(if $(wildcard grammar/parser.y),$(B)/gen/parser.c)
GEN_OBJ    := $(patsubst $(B)/gen/%.c,$(B)/obj/gen/%.o,$(GEN_LEXER) $(GEN_PARSER))

LIB_CORE     := $(B)/lib/libmc_core.a
LIB_SYNTH    := $(B)/lib/libmc_synth.a
LIB_OFFLINE  := $(B)/lib/libmc_offline.a
LIB_KB       := $(B)/lib/libmc_kb.a
LIB_GRAMMAR  := $(B)/lib/libmc_grammar.a
LIB_COMPILER := $(B)/lib/libmc_compiler.a
LIB_CLI      := $(B)/lib/libmc_cli.a

# Link order: users before what they use.
LIBS := $(LIB_CLI) $(LIB_COMPILER) $(LIB_GRAMMAR) $(LIB_KB) $(LIB_OFFLINE) $(LIB_SYNTH) $(LIB_CORE)

MOTIONC := $(B)/motionc

all: $(MOTIONC)

$(LIB_CORE):     $(call obj,$(CORE_SRC))
$(LIB_SYNTH):    $(call obj,$(SYNTH_SRC) $(SYNTH_CXX))
$(LIB_OFFLINE):  $(call obj,$(OFFLINE_SRC))
$(LIB_KB):       $(call obj,$(KB_SRC))
$(LIB_GRAMMAR):  $(call obj,$(GRAMMAR_SRC)) $(GEN_OBJ)
$(LIB_COMPILER): $(call obj,$(COMPILER_SRC))
$(LIB_CLI):      $(call obj,$(CLI_SRC))

$(B)/lib/%.a:
	@mkdir -p $(@D)
	@rm -f $@
	ar rcs $@ $^

$(B)/obj/%.o: %.c | $(GEN_LEXER) $(GEN_PARSER)
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) $(CFLAGS) -c $< -o $@

$(B)/obj/%.o: %.cc
	@mkdir -p $(@D)
	$(CXX) $(CPPFLAGS) $(CXXFLAGS) -c $< -o $@

$(B)/obj/gen/%.o: $(B)/gen/%.c
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) $(GEN_CFLAGS) -c $< -o $@

$(B)/gen/lexer.c: grammar/lexer.re $(GEN_PARSER)
	@mkdir -p $(@D)
	re2c -W --no-generation-date --no-version -o $@ $<

# lemon writes parser.c/.h next to its input; run it on a copy inside $(B)/gen.
$(B)/gen/parser.c: grammar/parser.y
	@mkdir -p $(@D)
	cp $< $(B)/gen/parser.y
	lemon -q -T/usr/share/lemon/lempar.c $(B)/gen/parser.y || { rm -f $@ $(B)/gen/parser.h; echo 'lemon: grammar has conflicts or errors' >&2; exit 1; }

# The scene KB schema is authored as SQL (kb/schema.sql) and embedded in the
# binary as a C string literal ('?' escaped: no trigraphs).
$(B)/gen/kb_schema.inc: kb/schema.sql
	@mkdir -p $(@D)
	sed -e 's/\\/\\\\/g' -e 's/"/\\"/g' -e 's/?/\\?/g' -e 's/^/"/' -e 's/$$/\\n"/' $< > $@.tmp && mv $@.tmp $@
$(B)/obj/kb/kb_schema.o: $(B)/gen/kb_schema.inc

$(MOTIONC): $(call obj,compiler/cli/main.c) $(LIBS)
	$(CC) $(LDFLAGS) -o $@ $< $(LIBS) $(LDLIBS)

# ---------------------------------------------------------------- deps
# Installs missing Debian packages when run as root; otherwise prints the line.
deps:
	@missing=""; for p in $(DEB_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q 'install ok installed' || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then \
	    echo "deps: installing$$missing"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing; \
	  else \
	    echo "deps: missing packages; run as root:"; \
	    echo "  apt-get update && apt-get install -y$$missing"; exit 1; \
	  fi; \
	fi

# ---------------------------------------------------------------- tests
UNIT_SRC  := $(wildcard tests/unit/test_*.c)
UNIT_BIN  := $(patsubst tests/unit/%.c,$(B)/tests/%,$(UNIT_SRC))
TEST_SUPPORT := $(call obj,$(wildcard tests/support/*.c))

$(B)/tests/%: $(B)/obj/tests/unit/%.o $(TEST_SUPPORT) $(LIBS)
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS) -o $@ $< $(TEST_SUPPORT) $(LIBS) $(LDLIBS)

tests: $(MOTIONC) $(UNIT_BIN)

run-tests: tests
	@MOCAP_DIR=$(abspath $(MOCAP)) MOTIONC=$(abspath $(MOTIONC)) BUILD=$(abspath $(B)) \
	  bash tests/run.sh $(UNIT_BIN)

check: deps
	@$(MAKE) --no-print-directory B=build/san SAN=1 run-tests

# ---------------------------------------------------------------- model, demo, bench
MODEL := build/models/default.model

# The default model, trained from the capture when missing, or when the manifest, a joint map or the
# code that trains it (offline pipeline, motion core, model store) changed.
model: $(MODEL)
$(MODEL): examples/models/default.train $(wildcard examples/models/*.map) $(OFFLINE_SRC) $(CORE_SRC) \
	runtime/synth/model_store.c runtime/synth/model_store.h
	@$(MAKE) --no-print-directory B=build/rel all
	@mkdir -p $(@D)
	build/rel/motionc train $< -o $@ --mocap $(MOCAP) --quiet

demo: deps
	@$(MAKE) --no-print-directory B=build/rel all
	@$(MAKE) --no-print-directory $(MODEL)
	@bash examples/demo.sh build/rel/motionc $(MOCAP) $(MODEL)

BENCH_SRC := $(wildcard tests/bench/bench_*.c)
BENCH_BIN := $(patsubst tests/bench/%.c,$(B)/bench/%,$(BENCH_SRC))

$(B)/bench/%: $(B)/obj/tests/bench/%.o $(LIBS)
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS) -o $@ $< $(LIBS) $(LDLIBS)

bench: deps
	@$(MAKE) --no-print-directory B=build/rel all build-bench
	@$(MAKE) --no-print-directory $(MODEL)
	@MOCAP_DIR=$(abspath $(MOCAP)) MOTIONC=$(abspath build/rel/motionc) bash tests/bench/run.sh build/rel/bench

.PHONY: build-bench
build-bench: $(BENCH_BIN)

# ---------------------------------------------------------------- fuzz
# libFuzzer harness of the lexer + parser, built with clang into $(B)/fuzz/.
# `make fuzz` runs it for FUZZ_TIME seconds over the seed corpus; new inputs
# it finds go to $(B)/fuzz/corpus.  Generated and non-grammar sources get -w
# (gcc's build already holds them to -Werror).
FUZZ_CC    := clang
FUZZ_FLAGS := -std=c11 -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
	-I. -I$(B)/gen -D_POSIX_C_SOURCE=200809L
FUZZ_DEPS  := runtime/core/diag.c runtime/core/fileio.c
FUZZ_BIN   := $(B)/fuzz/fuzz_parser
FUZZ_TIME  ?= 60

$(FUZZ_BIN): tests/fuzz/fuzz_parser.c $(GRAMMAR_SRC) $(FUZZ_DEPS) $(GEN_LEXER) $(GEN_PARSER) $(wildcard grammar/*.h)
	@mkdir -p $(@D)/obj
	for f in $(GEN_LEXER) $(GEN_PARSER) $(FUZZ_DEPS); do \
	  $(FUZZ_CC) $(FUZZ_FLAGS) -w -c $$f -o $(@D)/obj/$$(basename $$f .c).o || exit 1; done
	$(FUZZ_CC) $(FUZZ_FLAGS) $(WARN) -o $@ tests/fuzz/fuzz_parser.c $(GRAMMAR_SRC) \
	  $(patsubst %.c,$(@D)/obj/%.o,$(notdir $(GEN_LEXER) $(GEN_PARSER) $(FUZZ_DEPS)))

.PHONY: fuzz-build
fuzz-build: $(FUZZ_BIN)

fuzz: deps
	@$(MAKE) --no-print-directory fuzz-build
	@mkdir -p $(B)/fuzz/corpus
	$(FUZZ_BIN) -max_total_time=$(FUZZ_TIME) -max_len=4096 -print_final_stats=1 -dict=tests/fuzz/wi.dict \
	  -artifact_prefix=$(B)/fuzz/ $(B)/fuzz/corpus tests/fuzz/corpus

clean:
	rm -rf build

-include $(shell find $(B)/obj -name '*.d' 2>/dev/null)
