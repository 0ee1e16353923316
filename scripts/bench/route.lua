-- wrk script: POST /route cycling through the request bodies in $BODIES_DIR/route-*.json
-- (written by scripts/tools/make_route_requests.py); counts non-2xx answers.
--   BODIES_DIR=/tmp/x wrk -t2 -c4 -d60s --latency -s scripts/bench/route.lua http://127.0.0.1:PORT
local bodies = {}
local dir = os.getenv("BODIES_DIR") or "."
local listing = io.popen('ls "' .. dir .. '"/route-*.json')
for path in listing:lines() do
  local f = assert(io.open(path, "rb"))
  bodies[#bodies + 1] = f:read("*a")
  f:close()
end
listing:close()
assert(#bodies > 0, "no route-*.json in " .. dir)

local counter = 0
local threads = {}

function setup(thread)
  thread:set("id", #threads)
  threads[#threads + 1] = thread
end

function init(args)
  counter = id * 7
  failures = 0
end

function request()
  counter = counter + 1
  local body = bodies[(counter % #bodies) + 1]
  return wrk.format("POST", "/route", { ["Content-Type"] = "application/json" }, body)
end

function response(status, headers, body)
  if status < 200 or status > 299 then
    failures = failures + 1
    if failures <= 3 then
      io.stderr:write("HTTP " .. status .. ": " .. string.sub(body, 1, 200) .. "\n")
    end
  end
end

function done(summary, latency, requests)
  local failed = 0
  for _, t in ipairs(threads) do failed = failed + t:get("failures") end
  io.write(string.format(
    "RESULT bodies=%d requests=%d non2xx=%d socket_errors=%d rps=%.1f p50_ms=%.1f p90_ms=%.1f p99_ms=%.1f max_ms=%.1f\n",
    #bodies, summary.requests, failed,
    summary.errors.connect + summary.errors.read + summary.errors.write + summary.errors.timeout,
    summary.requests / (summary.duration / 1e6),
    latency:percentile(50) / 1e3, latency:percentile(90) / 1e3,
    latency:percentile(99) / 1e3, latency.max / 1e3))
end
