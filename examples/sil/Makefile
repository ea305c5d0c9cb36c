# The marc-sil/1 example controllers (docs/sil.md): make, then marc run sil_bench.yaml.
# One cc line each; -ffp-contract=off keeps the arithmetic term by term as marc's Python
# does it (no fused multiply-add), so the runs match marc's own to rounding.
CC ?= cc
CFLAGS ?= -O2 -std=c11 -Wall -Wextra -ffp-contract=off
PROGRAMS = build/pid_ctrl build/alg1_ctrl

all: $(PROGRAMS)

build/%: %.c sil.h control.h
	@mkdir -p build
	$(CC) $(CFLAGS) -o $@ $< -lm

clean:
	rm -rf build

.PHONY: all clean
