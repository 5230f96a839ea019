# The exported two-link controller on a recorded measurement file (README.md):
#   tvadapt export paper-two-link --prefix arm --out .   # arm.h, arm.c
#   make controller                                       # compiles main.c and arm.c
#   ./controller measurements.txt > torques.txt
CC ?= cc
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -Werror -pedantic

controller: main.c arm.c arm.h
	$(CC) $(CFLAGS) -o $@ main.c arm.c -lm

arm.c arm.h:
	tvadapt export paper-two-link --prefix arm --out .

torques.txt: controller measurements.txt
	./controller measurements.txt > $@

# the torques tvadapt's own step gives on the same file (record.py wrote them): the same to the last bit
check: torques.txt
	cmp torques.txt torques.expected.txt && echo "torques.txt: equal to tvadapt's step"

clean:
	rm -f controller torques.txt arm.c arm.h

.PHONY: check clean
