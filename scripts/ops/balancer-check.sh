#!/usr/bin/env bash
# compose.yaml's deployment on this machine, without containers: two `routelore serve`
# replicas over one PostgreSQL database behind stock nginx (Debian's package: `apt-get
# install nginx`) running deploy/nginx.conf, its upstream hosts rewritten to the local
# ports, then scripts/ops/smoke.sh through the balancer. Checks that nginx accepts the file
# (`nginx -t`) and that both replicas answered requests.
#   scripts/ops/balancer-check.sh            (BIN=target/release/routelore by default)
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=${BIN:-target/release/routelore}
admin=${ROUTELORE_TEST_POSTGRES_URL:-postgres://postgres@127.0.0.1:5432/test}
command -v nginx >/dev/null || { echo "nginx is not installed (apt-get install nginx)" >&2; exit 1; }
[[ -x $bin ]] || { echo "no binary at $bin (cargo build --release)" >&2; exit 1; }

db=routelore_balancer_$$
tmp=$(mktemp -d)
# nginx workers run as an unprivileged user when started as root: they write the temp dirs.
chmod 755 "$tmp"
pids=()
cleanup() {
    for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
    wait 2>/dev/null || true
    psql "$admin" -qc "DROP DATABASE IF EXISTS $db WITH (FORCE)" >/dev/null 2>&1 || true
    rm -rf "$tmp"
}
trap cleanup EXIT
psql "$admin" -qc "CREATE DATABASE $db"
url="${admin%/*}/$db"
free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
port_a=$(free_port); port_b=$(free_port); port_lb=$(free_port)

for r in a:$port_a b:$port_b; do
    name=${r%%:*} port=${r##*:}
    "$bin" serve --bind "127.0.0.1:$port" --database-url "$url" --replica-id "routelore-$name" \
        >"$tmp/routelore-$name.log" 2>&1 &
    pids+=($!)
done
for port in $port_a $port_b; do
    for _ in $(seq 100); do curl -fs "http://127.0.0.1:$port/healthz" >/dev/null && break; sleep 0.1; done
done

# The stock image's /etc/nginx/nginx.conf includes conf.d/*.conf inside `http`; so does
# this main file, with its paths under $tmp.
mkdir -p "$tmp/conf.d"
sed -e "s/routelore-a:8080/127.0.0.1:$port_a/" -e "s/routelore-b:8080/127.0.0.1:$port_b/" \
    -e "s/listen 8080;/listen 127.0.0.1:$port_lb;/" deploy/nginx.conf >"$tmp/conf.d/default.conf"
cat >"$tmp/nginx.conf" <<CONF
pid $tmp/nginx.pid;
error_log $tmp/error.log warn;
events { worker_connections 1024; }
http {
    log_format upstream '\$request \$status \$upstream_addr';
    access_log $tmp/access.log upstream;
    client_body_temp_path $tmp/body;
    proxy_temp_path $tmp/proxy;
    fastcgi_temp_path $tmp/fastcgi;
    uwsgi_temp_path $tmp/uwsgi;
    scgi_temp_path $tmp/scgi;
    include $tmp/conf.d/*.conf;
}
CONF
nginx -t -p "$tmp" -c "$tmp/nginx.conf"
nginx -p "$tmp" -c "$tmp/nginx.conf" -g 'daemon off;' &
pids+=($!)
for _ in $(seq 50); do curl -fs "http://127.0.0.1:$port_lb/healthz" >/dev/null && break; sleep 0.1; done

scripts/ops/smoke.sh "http://127.0.0.1:$port_lb"
echo "== requests per replica (nginx access log)" >&2
awk '{print $NF}' "$tmp/access.log" | sort | uniq -c >&2
served=$(awk '{print $NF}' "$tmp/access.log" | sort -u | grep -c "127.0.0.1:\($port_a\|$port_b\)" || true)
[[ $served -eq 2 ]] || { echo "FAIL: not both replicas answered through nginx" >&2; exit 1; }
echo "balancer check passed: two replicas behind nginx $(nginx -v 2>&1 | sed 's/.*\///')" >&2
