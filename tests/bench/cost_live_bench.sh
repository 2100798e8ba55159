#!/usr/bin/env bash
# System calls of `rimodo run` per input frame, on vcan (issue 20). Run through tests/vcan/vcan-run.
# usage: cost_live_bench.sh RIMODO WORKDIR INPUT_LOG CONFIG [SECONDS]
# INPUT_LOG (candump -L on vcan0) is played in real time with canplayer while `rimodo run --config
# CONFIG` handles it. Two phases of SECONDS each, after 2 s:
#  1. untraced: rimodo's own counters (SIGUSR1 logs them) at its start and end give the input
#     frames, the recvmmsg calls that returned frames and the sendmmsg calls (the frames a call);
#  2. traced: strace attaches to every thread of rimodo and records each system call. Prints, for
#     the I/O thread (the main thread) and for the others (the solver's), the calls by name and per
#     input frame, the input frames being what recvmmsg returned meanwhile. A traced call costs
#     far more in user-mode Linux (ptrace in the guest), so the loop wakes less often and reads
#     more frames a call than untraced: phase 1's frames per call say how far apart the two are.
#     Then the I/O thread's wake-ups: the commonest sequences of calls from one epoll_wait to the next.
# Counts, not seconds. Asserts nothing.
set -uo pipefail
rimodo=$1
work=$2
input=$3
config=$4
seconds=${5:-20}
rm -rf "$work" && mkdir -p "$work"
pids=()
trap 'for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; wait 2>/dev/null' EXIT

"$rimodo" run --config "$config" 2> "$work/rimodo.err" &
rimodo_pid=$!
pids+=($rimodo_pid)
# Its signal handlers are in place once it says it runs (start-up takes seconds in a loaded
# user-mode Linux; a SIGUSR1 before that kills it).
for _ in $(seq 300); do grep -q " running: reading" "$work/rimodo.err" 2>/dev/null && break; sleep 0.1; done
sleep 0.5
canplayer -I "$input" &
pids+=($!)
sleep 2
counters() { grep -E "vcan0 \((up|down|gone)\): rx" "$work/rimodo.err" | tail -n 1; }
kill -USR1 "$rimodo_pid"; sleep 0.2; before=$(counters)
sleep "$seconds"
kill -USR1 "$rimodo_pid"; sleep 0.2; after=$(counters)
# -f with -p: every thread of the process. One line per call; a call another thread interrupted
# is split into "<unfinished ...>" and "<... resumed>", counted once (on its first half).
strace -f -qq -s 0 -e signal=none -o "$work/trace" -p "$rimodo_pid" &
strace_pid=$!
sleep "$seconds"
kill -INT "$strace_pid"; wait "$strace_pid" 2>/dev/null
kill -INT "$rimodo_pid"; wait "$rimodo_pid" 2>/dev/null
for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; wait 2>/dev/null; pids=()

echo "== rimodo run on vcan (kernel $(uname -r)): its counters over ${seconds} s, then its system calls over ${seconds} s (strace -f -p) =="
field() { sed -E "s/.*$2 ([0-9]+).*/\1/" <<<"$1"; }
empty() { sed -E -n "s/.*and ([0-9]+) that found nothing.*/\1/p" <<<"$1"; }  # absent before ReactorSocket
awk -v f0="$(field "$before" "rx")" -v f1="$(field "$after" "rx")" -v r0="$(field "$before" "recvmmsg")" -v r1="$(field "$after" "recvmmsg")" \
    -v e0="$(empty "$before")" -v e1="$(empty "$after")" \
    -v t0="$(field "$before" "tx")" -v t1="$(field "$after" "tx")" -v s0="$(field "$before" "sendmmsg")" -v s1="$(field "$after" "sendmmsg")" 'BEGIN {
  f = f1 - f0; r = r1 - r0; t = t1 - t0; s = s1 - s0; e = e1 - e0
  if (f <= 0 || r <= 0) { print "untraced: no input frames counted"; exit }
  printf "untraced: %d input frames, %d recvmmsg calls (%.2f frames a call, %.3f calls a frame", f, r, f / r, r / f
  if (e1 != "") printf "; and %d that found nothing, %.3f a frame", e, e / f
  printf "), %d output frames in %d sendmmsg calls (%.2f a call, %.3f calls an input frame)\n", t, s, s ? t / s : 0, s / f
}'
awk -v main="$rimodo_pid" '
  {
    tid = $1; rest = $0; sub(/^[0-9]+ +/, "", rest)
    if (rest ~ /^<\.\.\. [a-z_0-9]+ resumed>/) { line = rest } else {
      name = rest; sub(/\(.*/, "", name)
      if (name !~ /^[a-z_0-9]+$/) next
      who = tid == main ? "io" : "other"
      n[who, name]++; total[who]++; names[name] = 1
      # Wake-ups of the I/O thread: the calls from one epoll_wait to the next, as a sequence.
      if (who == "io") {
        if (name == "epoll_wait") { if (seq != "") wakes[seq]++; seq = name } else if (seq != "") seq = seq " " name
      }
      line = rest
    }
    # Frames in and out: what recvmmsg and sendmmsg returned (on the call or on its resumed half).
    if (line ~ /recvmmsg/ && match(line, /= [0-9]+$/)) rx += substr(line, RSTART + 2)
    if (line ~ /sendmmsg/ && match(line, /= [0-9]+$/)) tx += substr(line, RSTART + 2)
  }
  END {
    if (rx == 0) { print "no input frames received while traced"; exit 1 }
    printf "input frames received (recvmmsg): %d; output frames sent (sendmmsg): %d\n", rx, tx
    for (who in total) {
      printf "%s thread%s: %d calls, %.3f per input frame:", who == "io" ? "I/O (main)" : "other", who == "io" ? "" : "s", total[who], total[who] / rx
      for (name in names) if ((who, name) in n) printf " %s %d (%.3f)", name, n[who, name], n[who, name] / rx
      printf "\n"
    }
    nw = 0; for (q in wakes) { nw += wakes[q]; order[++k] = q }
    # The commonest sequences first (a simple sort: there are few).
    for (i = 1; i <= k; i++) for (j = i + 1; j <= k; j++) if (wakes[order[j]] > wakes[order[i]]) { t = order[i]; order[i] = order[j]; order[j] = t }
    printf "I/O thread wake-ups: %d (%.3f per input frame); the commonest sequences of calls, epoll_wait to the next:\n", nw, nw / rx
    for (i = 1; i <= k && i <= 8; i++) printf "  %6d (%4.1f %%)  %s\n", wakes[order[i]], 100 * wakes[order[i]] / nw, order[i]
  }' "$work/trace"
grep -E "vcan0 \((up|down|gone)\): rx" "$work/rimodo.err" | tail -n 1 | sed 's/^.*info /rimodo: /'
