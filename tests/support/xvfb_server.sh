#!/usr/bin/env bash
# One Xvfb server for a whole test run (the ctest fixture `xvfb` of tests/CMakeLists.txt), so
# that no test depends on xvfb-run's own exit code or messages.
# Usage: xvfb_server.sh start DIR   starts Xvfb on a free display (Xvfb -displayfd picks it) and
#                                   writes its number to DIR/display once the server accepts
#                                   clients; exits 1 with one line if it does not within 20 s
#        xvfb_server.sh stop DIR    stops the server that `start` left in DIR
set -euo pipefail
usage="usage: xvfb_server.sh start|stop DIR"
[[ $# -eq 2 ]] || { echo "$usage" >&2; exit 2; }
dir=$2
case "$1" in
  start)
    mkdir -p "$dir"
    if [[ -f $dir/pid ]] && kill -0 "$(cat "$dir/pid")" 2>/dev/null; then
      kill "$(cat "$dir/pid")" 2>/dev/null || true  # a server an interrupted run left behind
    fi
    rm -f "$dir/display" "$dir/display.tmp" "$dir/pid"
    # setsid: the server outlives this script (ctest's setup test) in a session of its own;
    # its output goes to a log, so ctest does not wait on its pipes.
    setsid Xvfb -displayfd 3 -screen 0 1280x1024x24 -nolisten tcp -noreset \
      3>"$dir/display.tmp" >"$dir/xvfb.log" 2>&1 </dev/null &
    echo $! >"$dir/pid"
    for _ in $(seq 200); do
      if [[ -s $dir/display.tmp ]] && grep -q '^[0-9][0-9]*$' "$dir/display.tmp"; then
        mv "$dir/display.tmp" "$dir/display"
        echo "Xvfb :$(cat "$dir/display") (pid $(cat "$dir/pid"))"
        exit 0
      fi
      kill -0 "$(cat "$dir/pid")" 2>/dev/null || break
      sleep 0.1
    done
    echo "error: Xvfb did not start; see $dir/xvfb.log" >&2
    exit 1
    ;;
  stop)
    if [[ -f $dir/pid ]]; then
      pid=$(cat "$dir/pid")
      kill "$pid" 2>/dev/null || true
      for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
      kill -9 "$pid" 2>/dev/null || true
    fi
    rm -f "$dir/display" "$dir/pid"
    ;;
  *) echo "$usage" >&2; exit 2 ;;
esac
