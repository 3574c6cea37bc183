#!/bin/bash
# Validate the manifests against the Kubernetes API's OpenAPI schemas with
# kubernetes-validate (from PyPI, installed into a throwaway venv), strict:
# unknown fields are errors. This checks field names and types, not values
# the schema leaves as free strings (e.g. a misspelt completionMode) and
# not anything a cluster would decide (quotas, the storage class).
#
#   deploy/k8s/validate.sh [KUBERNETES_VERSION ...]   (default: 1.29.0 1.37.0)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
venv=${VENV:-/tmp/caustica-kubernetes-validate}
[ -x "$venv/bin/kubernetes-validate" ] || {
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q kubernetes-validate
}
versions=("$@")
[ ${#versions[@]} -gt 0 ] || versions=(1.29.0 1.37.0)
for v in "${versions[@]}"; do
    "$venv/bin/kubernetes-validate" --strict -k "$v" "$here"/*.yaml
done
