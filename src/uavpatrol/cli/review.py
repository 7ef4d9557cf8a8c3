"""``uavpatrol review DATASET``: look over a labelled folder in the browser and reject frames."""

from __future__ import annotations


def register(subparsers) -> None:
    review = subparsers.add_parser("review", help="review a labelled folder in the browser and reject bad frames")
    review.add_argument("dataset", help="folder written by `uavpatrol label`")
    review.add_argument("--port", type=int, default=8765, help="local port of the page (default 8765; 0: any free)")
    review.add_argument("--no-browser", action="store_true", help="only print the page's address")
    review.set_defaults(handler=run_review)


def run_review(args) -> int:
    import webbrowser

    from uavpatrol.errors import UserError
    from uavpatrol.labeling.review import ReviewServer

    try:
        server = ReviewServer(args.dataset, args.port)
    except OSError as exc:
        raise UserError(f"cannot serve on port {args.port}: {exc.strerror}; give another --port") from exc
    print(f"reviewing {args.dataset} at {server.url} (rejects saved to rejected.csv); Ctrl-C to stop", flush=True)
    if not args.no_browser:
        webbrowser.open(server.url)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.httpd.server_close()
    return 0
