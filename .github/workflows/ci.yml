# The steps of .ci/run on GitHub Actions (Debian, where the packages have the names .ci/run uses),
# with the regenerated reports/ uploaded as an artifact.
name: ci
on: [push, pull_request]
jobs:
  ci:
    runs-on: ubuntu-latest
    container: python:3.11-bookworm
    timeout-minutes: 20
    steps:
      - uses: actions/checkout@v4
      - name: mark the checkout safe for git (container user)
        run: git config --global --add safe.directory "$GITHUB_WORKSPACE"
      - name: system packages, README commands, tests, reports regenerated and compared (.ci/run)
        run: .ci/run
      - name: upload the reports
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: reports
          path: reports/
